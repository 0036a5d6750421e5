// The readers and printers of scene fields, shared by scene.cpp and the stop rules
// (stop_rule_*.cpp): each refusal is a SceneError naming the field and what is allowed.
#pragma once

#include <cstdint>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace jamflow::scene_fields {

// The shortest decimal that reads back to the same double.
std::string format_number(double value);
// Bytes outside ASCII written as \xNN, so the text is valid UTF-8 whatever it quotes.
std::string ascii_only(const std::string& text);
// -0 read as 0: the one double value with two spellings (f = -0.0 is the scene f = 0).
inline double canonical_number(double x) { return x == 0.0 ? 0.0 : x; }

[[noreturn]] void refuse(const std::string& field, const std::string& message);
// A finite number at doc[key]; `field` is its dotted name in messages.
double read_number(const nlohmann::json& doc, const std::string& key, const std::string& field);
// A number that must lie in [lo, hi] (or (lo, hi] when lo_open).
double read_in_range(const nlohmann::json& doc, const std::string& key, const std::string& field, double lo, double hi,
                     bool lo_open);
// An integer in [lo, hi] (a float with an integer value, e.g. 2e6, is one).
std::int64_t read_integer(const nlohmann::json& doc, const std::string& key, const std::string& field, std::int64_t lo,
                          std::int64_t hi);
// Refuses a key of doc outside `allowed`, naming it as prefix + key and listing the allowed ones.
void refuse_unknown_keys(const nlohmann::json& doc, const std::set<std::string>& allowed, const std::string& prefix);

}  // namespace jamflow::scene_fields
