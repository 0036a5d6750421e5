// 1000 fuzzed scene documents through parse_scene_text: wrong types, NaN and Inf, huge and
// negative numbers, missing and unknown keys, deep nesting, invalid UTF-8, truncation. Each is
// refused with a SceneError (a field and a message that is itself valid UTF-8) or accepted
// as a scene that satisfies every limit; a handful of the accepted ones are run briefly.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "stress_checks.hpp"

namespace jamflow {
namespace {

using Fields = std::vector<std::pair<std::string, std::string>>;  // key, raw JSON text of the value

Fields valid_fields() {
  return {{"phi0", "0.85"},
          {"H", "6"},
          {"f", "0.001"},
          {"L", "6"},
          {"size_ratio", "1.4"},
          {"eta", "1"},
          {"dt", "0.05"},
          {"seed", "7"},
          {"prep_force", "0.01"},
          {"prep_time", "5"},
          {"stop", R"({"rule": "fixed", "time": 2})"},
          {"max_time", "10"},
          {"threads", "1"}};
}

std::string join(const Fields& fields) {
  std::string text = "{";
  for (std::size_t i = 0; i < fields.size(); ++i) {
    text += (i ? ", \"" : "\"") + fields[i].first + "\": " + fields[i].second;
  }
  return text + "}";
}

class Fuzzer {
 public:
  explicit Fuzzer(std::uint64_t seed) : m_rng(seed) {}

  std::size_t below(std::size_t n) { return static_cast<std::size_t>(m_rng() % n); }
  template <class T> const T& pick(const std::vector<T>& options) { return options[below(options.size())]; }

  // A value that is wrong in type or range, or at the edge of what a double holds.
  std::string bad_value() {
    static const std::vector<std::string> values = {"NaN",
                                                    "nan",
                                                    "Infinity",
                                                    "-Infinity",
                                                    "inf",
                                                    "1e400",
                                                    "-1e400",
                                                    "1e308",
                                                    "-1e308",
                                                    "4.9e-324",
                                                    "-0.0",
                                                    "0",
                                                    "-1",
                                                    "-0.5",
                                                    "1e-320",
                                                    "18446744073709551615",
                                                    "18446744073709551616",
                                                    "99999999999999999999999999",
                                                    "-9223372036854775808",
                                                    "9223372036854775807",
                                                    "2147483648",
                                                    "\"0.85\"",
                                                    "\"\"",
                                                    "null",
                                                    "true",
                                                    "false",
                                                    "[]",
                                                    "[0.85]",
                                                    "{}",
                                                    R"({"value": 1})",
                                                    "1.5",
                                                    "3.0",
                                                    "0.2",
                                                    "0.20000000000000001",
                                                    "0.95",
                                                    "0.9500000000001",
                                                    "1e-4",
                                                    "5",
                                                    "4.999999999",
                                                    "100000.5",
                                                    "1e15",
                                                    "9007199254740993",
                                                    "0x10",
                                                    "01",
                                                    "+1",
                                                    ".5",
                                                    "1.",
                                                    "1e",
                                                    "--1",
                                                    "\"\\u0000\"",
                                                    "\"\\ud800\""};
    if (below(4) == 0) {  // a random number over many decades, either sign
      const double magnitude = std::pow(10.0, static_cast<double>(below(40)) - 20.0);
      const double x = (below(2) ? -1.0 : 1.0) * magnitude * (static_cast<double>(below(1000)) / 100.0);
      std::ostringstream out;
      out.precision(17);
      out << x;
      return out.str();
    }
    return pick(values);
  }

  std::string invalid_utf8() {
    static const std::vector<std::string> sequences = {"\xff",
                                                       "\xfe\xff",
                                                       "\xc0\xaf",
                                                       "\xe0\x80\xaf",
                                                       "\xed\xa0\x80",
                                                       "\x80",
                                                       "\xc3",
                                                       "\xf8\x88\x80\x80\x80",
                                                       "\xf4\x90\x80\x80"};
    return pick(sequences);
  }

  std::string nested(std::size_t depth, bool balanced) {
    const bool arrays = below(2) == 0;
    std::string text;
    for (std::size_t i = 0; i < depth; ++i) text += arrays ? "[" : "{\"a\":";
    text += "1";
    if (balanced) {
      for (std::size_t i = 0; i < depth; ++i) text += arrays ? "]" : "}";
    }
    return text;
  }

  std::string document() {
    Fields fields = valid_fields();
    const std::size_t strategy = below(11);
    switch (strategy) {
      case 0:  // one field gets a bad value
      case 1: pick_field(fields).second = bad_value(); break;
      case 2: {  // several fields get bad values
        const std::size_t count = 2 + below(4);
        for (std::size_t k = 0; k < count; ++k) pick_field(fields).second = bad_value();
        break;
      }
      case 3:  // a key goes missing (required ones included)
        fields.erase(fields.begin() + static_cast<long>(below(fields.size())));
        if (below(2)) fields.erase(fields.begin() + static_cast<long>(below(fields.size())));
        break;
      case 4:  // unknown keys, at the top or inside stop, or a duplicate
        if (below(3) == 0) {
          fields.push_back({"stop", R"({"rule": "steady", "rel_tol": 0.01, "colour": "red"})"});
        } else if (below(2)) {
          fields.push_back({pick(std::vector<std::string>{"colour", "PHI0", "phi0 ", "", "stop.rel_tol", "accuracy",
                                                          "\\u00e9t\\u00e9"}),
                            bad_value()});
        } else {
          fields.push_back(pick_field(fields));
          fields.back().second = bad_value();
        }
        break;
      case 5:  // deep nesting, as a field's value or around the whole document
        if (below(2)) {
          pick_field(fields).second = nested(1 + below(20000), below(4) != 0);
        } else {
          const std::string inner = join(fields);
          const std::size_t depth = 1 + below(5000);
          return std::string(depth, '[') + inner + std::string(below(2) ? depth : below(depth), ']');
        }
        break;
      case 6: {  // invalid UTF-8 in a key, a string value or outside strings
        const std::string bytes = invalid_utf8();
        const std::size_t where = below(3);
        if (where == 0) fields.push_back({"k" + bytes, "1"});
        if (where == 1) pick_field(fields).second = "\"" + bytes + "\"";
        if (where == 2) {
          std::string text = join(fields);
          text.insert(below(text.size() + 1), bytes);
          return text;
        }
        break;
      }
      case 7: {  // truncated or with bytes flipped
        std::string text = join(fields);
        if (below(2)) return text.substr(0, below(text.size()));
        const std::size_t flips = 1 + below(4);
        for (std::size_t k = 0; k < flips; ++k) text[below(text.size())] = static_cast<char>(below(256));
        return text;
      }
      case 8: {  // the stop rule in every wrong shape
        static const std::vector<std::string> stops = {R"({"rule": "steady", "rel_tol": 0})",
                                                       R"({"rule": "steady", "rel_tol": 1e400})",
                                                       R"({"rule": "steady", "rel_tol": "0.1"})",
                                                       R"({"rule": "fixed"})",
                                                       R"({"rule": "fixed", "time": -1})",
                                                       R"({"rule": "fixed", "time": 0})",
                                                       R"({"rule": 1})",
                                                       R"({"rule": null})",
                                                       R"({})",
                                                       R"([])",
                                                       R"("steady")",
                                                       R"({"rule": "steady", "time": 5})",
                                                       R"({"rule": "fixed", "time": 1e9})",
                                                       R"({"rule": "fixed", "time": 2, "rel_tol": 0.1})",
                                                       R"({"rule": "steady"})",
                                                       R"({"rule": "STEADY"})"};
        pick_field(fields).second = bad_value();
        for (auto& field : fields) {
          if (field.first == "stop") field.second = pick(stops);
        }
        break;
      }
      case 9:  // not an object at all
        return pick(std::vector<std::string>{"", " ", "null", "[]", "1", "\"scene\"", "[{\"phi0\": 0.85}]", "{", "}",
                                             "{}", "{\"phi0\": 0.85, \"H\": 6, \"f\": 0}garbage", "\xef\xbb\xbf{}"});
      default: {  // plausible scenes with numbers near and across the limits, so that many are accepted
        auto number = [&](double lo, double hi) {
          std::ostringstream out;
          out.precision(17);
          out << lo + (hi - lo) * static_cast<double>(below(10001)) / 10000.0;
          return out.str();
        };
        fields = {{"phi0", number(-0.05, 1.0)},
                  {"H", number(4.0, 12.0)},
                  {"f", number(-0.01, 0.05)},
                  {"L", std::to_string(static_cast<int>(below(12)))},
                  {"size_ratio", number(0.9, 3.2)},
                  {"eta", number(-0.5, 12.0)},
                  {"dt", number(0.0, 0.25)},
                  {"seed", std::to_string(below(100))},
                  {"stop", R"({"rule": "fixed", "time": 1})"},
                  {"max_time", "2"},
                  {"prep_time", number(0.0, 3.0)}};
        const std::size_t drops = below(3);
        for (std::size_t k = 0; k < drops && fields.size() > 3; ++k) {
          fields.erase(fields.begin() + 3 + static_cast<long>(below(fields.size() - 3)));
        }
        break;
      }
    }
    return join(fields);
  }

 private:
  std::pair<std::string, std::string>& pick_field(Fields& fields) { return fields[below(fields.size())]; }
  std::mt19937_64 m_rng;
};

// Every limit the validator promises, checked on an accepted scene.
void expect_within_limits(const Scene& scene, const std::string& text) {
  EXPECT_TRUE(scene.phi0 > 0.0 && scene.phi0 <= SceneLimits::phi0_max) << text;
  EXPECT_TRUE(scene.H >= SceneLimits::H_min && scene.H <= SceneLimits::H_max) << text;
  EXPECT_TRUE(scene.f >= 0.0 && scene.f <= SceneLimits::f_max) << text;
  EXPECT_TRUE(scene.L >= SceneLimits::L_min && scene.L <= SceneLimits::L_max && 2.0 * scene.size_ratio <= scene.L)
      << text;
  EXPECT_TRUE(scene.dt > 0.0 && scene.dt <= SceneLimits::dt_max) << text;
  EXPECT_TRUE(scene.dt * scene.eta <= SceneLimits::dt_eta_max) << text;
  EXPECT_TRUE(scene.eta >= 0.0 && scene.eta <= SceneLimits::eta_max) << text;
  for (const double x : {scene.prep_force, scene.prep_time, scene.max_time}) {
    EXPECT_TRUE(std::isfinite(x) && x >= 0.0) << text;
  }
  // The stop rule's numbers (rel_tol, balance_tol, time, max_iterations), as its canonical form has them.
  const nlohmann::json stop = scene.stop->canonical_json();
  for (const auto& item : stop.items()) {
    if (item.value().is_number()) EXPECT_TRUE(std::isfinite(item.value().get<double>()) && item.value() > 0) << text;
  }
  const std::int64_t n = particle_count(scene);
  EXPECT_TRUE(n >= 2 && n <= SceneLimits::max_particles) << text;
  // The canonical form reads back to the same scene.
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(scene))), canonical_text(scene)) << text;
}

TEST(SceneFuzz, ThousandDocumentsAreRefusedWithAMessageOrAccepted) {
  Fuzzer fuzzer(20261212);
  int accepted = 0, refused = 0, ran = 0;
  std::map<std::string, int> refused_by_field;
  for (int i = 0; i < 1000; ++i) {
    const std::string text = fuzzer.document();
    const std::string shown = nlohmann::json(text).dump(-1, ' ', true, nlohmann::json::error_handler_t::replace);
    try {
      const Scene scene = parse_scene_text(text);
      ++accepted;
      expect_within_limits(scene, shown);
      // A handful of the small accepted scenes are run, briefly.
      if (ran < 6 && particle_count(scene) <= 60) {
        Scene brief = scene;
        brief.prep_time = std::min(brief.prep_time, 2.0);
        brief.max_time = 1.0;
        Simulation simulation(brief);
        const auto start = std::chrono::steady_clock::now();
        EXPECT_TRUE(simulation.run([&](const Progress&) {
          return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < 60.0;
        })) << shown;
        // One unit of production cannot balance forces; only finiteness or an unstable report is asked.
        stress::check_result(simulation, std::numeric_limits<double>::infinity());
        ++ran;
      }
    } catch (const SceneError& error) {
      ++refused;
      ++refused_by_field[error.field()];
      const std::string message = error.what();
      EXPECT_FALSE(message.empty()) << shown;
      // Lower-case, unless it starts with the field's own name ("L must be ...").
      EXPECT_TRUE(std::islower(static_cast<unsigned char>(message[0])) ||
                  (!error.field().empty() && message.rfind(error.field(), 0) == 0))
          << message;
      // The message goes out in JSON bodies: it must be valid UTF-8.
      EXPECT_NO_THROW(static_cast<void>(nlohmann::json(message).dump())) << shown;
      EXPECT_NO_THROW(static_cast<void>(nlohmann::json(error.field()).dump())) << shown;
    } catch (const std::exception& error) {
      ADD_FAILURE() << "not a SceneError: " << error.what() << " for " << shown;
    }
  }
  std::cout << accepted << " accepted (" << ran << " run), " << refused << " refused; refusals by field:";
  for (const auto& [field, count] : refused_by_field)
    std::cout << " " << (field.empty() ? "(document)" : field) << " " << count;
  std::cout << "\n";
  EXPECT_EQ(accepted + refused, 1000);
  EXPECT_GE(accepted, 20);
  EXPECT_GE(ran, 3);
}

}  // namespace
}  // namespace jamflow

namespace jamflow {
namespace {

TEST(AccuracyPreset, FastHalvesTheStepAndAnExplicitDtWins) {
  const std::string base = R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2)";
  EXPECT_DOUBLE_EQ(parse_scene_text(base + "}").dt, 0.05);
  EXPECT_DOUBLE_EQ(parse_scene_text(base + R"(, "accuracy": "paper"})").dt, 0.05);
  const Scene fast = parse_scene_text(base + R"(, "accuracy": "fast"})");
  EXPECT_DOUBLE_EQ(fast.dt, 0.1);
  EXPECT_DOUBLE_EQ(parse_scene_text(base + R"(, "accuracy": "fast", "dt": 0.02})").dt, 0.02);
  // The preset is a shorthand: its identity is that of the resolved fields.
  EXPECT_EQ(scene_hash(fast), scene_hash(parse_scene_text(base + R"(, "dt": 0.1})")));
  for (const char* bad : {R"("FAST")", R"("")", "1", "null", R"(["fast"])"}) {
    try {
      parse_scene_text(base + R"(, "accuracy": )" + bad + "}");
      ADD_FAILURE() << "accepted accuracy " << bad;
    } catch (const SceneError& error) {
      EXPECT_EQ(error.field(), "accuracy");
      EXPECT_EQ(std::string(error.what()).rfind("accuracy must be \"paper\" or \"fast\", got ", 0), 0u) << error.what();
    }
  }
  // With strong damping the preset's step is refused like an explicit one.
  EXPECT_THROW(parse_scene_text(base + R"(, "accuracy": "fast", "eta": 6})"), SceneError);
}

}  // namespace
}  // namespace jamflow
