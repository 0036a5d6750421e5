// The parse functions of the stop rules, one per stop_rule_<name>.cpp, that the table
// (stop_rule_table.cpp) names; and the steady test's tolerances, which steady and classify
// both read. Internal to the kernel.
#pragma once

#include <memory>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "jamflow/stop_rule.hpp"

namespace jamflow::stop_rules {

std::shared_ptr<const StopRule> parse_steady(const nlohmann::json& doc);
std::shared_ptr<const StopRule> parse_fixed(const nlohmann::json& doc);
std::shared_ptr<const StopRule> parse_classify(const nlohmann::json& doc);
std::shared_ptr<const StopRule> parse_static(const nlohmann::json& doc);

// stop.rel_tol and stop.balance_tol, each in [1e-4, 0.5] (defaults WindowTolerances{}), after
// refusing keys outside "rule", those two and `more_keys`.
WindowTolerances read_window_tolerances(const nlohmann::json& doc, const std::set<std::string>& more_keys);
// Writes both into the canonical "stop" object.
void write_window_tolerances(const WindowTolerances& tolerances, nlohmann::json& stop);

}  // namespace jamflow::stop_rules
