// A stop rule as an object the protocol asks: what it samples, when it says stop, which stop
// reason it ends with, and how its parameters are parsed and printed. Every rule is found by
// its name (stop.rule) in one table (stop_rule_table.cpp), whose rows are the kernel's
// stop_rule_<name>.cpp files; adding one is a file of its own (a StopRule and its parse_<name>,
// e.g. stop_rule_fixed.cpp) and its test.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/stop_rules.hpp"

namespace jamflow {

// FIRE iterations of a relaxation's last growth stage before it stops unconverged.
inline constexpr std::int64_t k_default_fire_max_iterations = 200000;

// The steady test's tolerances (stop_rules.hpp, is_steady): the relative standard error of <Q>
// over the averaging window, and its x-momentum balance |<F_plates,x> + M f| / (M f).
struct WindowTolerances {
  double rel_tol = 0.02;
  double balance_tol = 0.01;
};

class StopRule {
 public:
  virtual ~StopRule() = default;
  // stop.rule: the rule's name in the table.
  virtual const char* name() const = 0;
  // The canonical "stop" object: "rule" and every parameter that is part of the identity
  // (a parameter added later is written only when it is not its default, so stored scenes keep
  // their text).
  virtual nlohmann::json canonical_json() const = 0;

  // ---- relaxation ----
  // false: the run is the FIRE relaxation (no production; it ends with stop_reason "relaxed"
  // and status "static"), and the scene must have f = 0.
  virtual bool has_production() const { return true; }
  // Without production: whether the preparation flow runs between the relaxation of the
  // placement and the final relaxation (which then starts from the family's prepared state).
  virtual bool relaxes_after_preparation() const { return false; }
  // Without production: FIRE's cap on the last growth stage of the relaxation that ends the run.
  virtual std::int64_t relaxation_cap() const { return k_default_fire_max_iterations; }

  // ---- production (f > 0 for the window questions) ----
  // What it samples: the tolerances with which the protocol judges the averaging window at each
  // completed profile chunk (the steady test ends the run with stop_reason "steady"; the
  // threshold classifier records its first settled side; a max_time stop while Q drifts is
  // "unsettled"). nullptr: the window is not judged.
  virtual const WindowTolerances* window_tolerances() const { return nullptr; }
  // Whether the classifier's settled side ends the run (stop_reason "classified", the status
  // that side's: "flowing" above Q_th, "below_threshold" below).
  virtual bool stops_on_side(ThresholdSide /*side*/) const { return false; }
  // The production time at which the rule ends the run (stop_reason "fixed_time"); +inf for none.
  virtual double production_time_limit() const { return std::numeric_limits<double>::infinity(); }
};

// The default rule: steady with its default tolerances.
std::shared_ptr<const StopRule> default_stop_rule();

// Parses a scene's "stop" object through the table, by its "rule"; throws SceneError naming the
// field (stop.rule, stop.<parameter>) and what is allowed.
std::shared_ptr<const StopRule> parse_stop_rule(const nlohmann::json& doc);

// One row of the table: the name and the function that reads the rule's parameters from the
// "stop" object (whose "rule" is the name; unknown keys are the function's to refuse).
struct StopRuleEntry {
  const char* name;
  std::shared_ptr<const StopRule> (*parse)(const nlohmann::json& doc);
};
const std::vector<StopRuleEntry>& stop_rule_table();

}  // namespace jamflow
