// The table of stop rules, found by name. Its rows are the kernel's stop_rule_<name>.cpp files:
// kernel/CMakeLists.txt writes one JAMFLOW_STOP_RULE(<name>) line per file, in name order, into
// the generated stop_rule_names.inc, and each file defines stop_rules::parse_<name>.
#include "jamflow/stop_rule.hpp"

#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow {

namespace stop_rules {
#define JAMFLOW_STOP_RULE(name) std::shared_ptr<const StopRule> parse_##name(const nlohmann::json& doc);
#include "stop_rule_names.inc"
#undef JAMFLOW_STOP_RULE
}  // namespace stop_rules

const std::vector<StopRuleEntry>& stop_rule_table() {
  static const std::vector<StopRuleEntry> table = {
#define JAMFLOW_STOP_RULE(name) {#name, stop_rules::parse_##name},
#include "stop_rule_names.inc"
#undef JAMFLOW_STOP_RULE
  };
  return table;
}

namespace {

// "classify", "fixed", "static" or "steady": the table's names for messages.
std::string rule_names() {
  const auto& table = stop_rule_table();
  std::string names;
  for (std::size_t r = 0; r < table.size(); ++r) {
    if (r > 0) names += r + 1 == table.size() ? " or " : ", ";
    names += std::string("\"") + table[r].name + "\"";
  }
  return names;
}

}  // namespace

std::shared_ptr<const StopRule> default_stop_rule() {
  static const std::shared_ptr<const StopRule> steady = stop_rules::parse_steady({{"rule", "steady"}});
  return steady;
}

std::shared_ptr<const StopRule> parse_stop_rule(const nlohmann::json& doc) {
  if (!doc.is_object()) {
    scene_fields::refuse("stop", "stop must be an object like {\"rule\": \"steady\", \"rel_tol\": 0.02}");
  }
  if (!doc.contains("rule")) scene_fields::refuse("stop.rule", "stop.rule is required: " + rule_names());
  const nlohmann::json& rule = doc.at("rule");
  if (!rule.is_string()) scene_fields::refuse("stop.rule", "stop.rule must be " + rule_names());
  for (const StopRuleEntry& entry : stop_rule_table()) {
    if (rule.get<std::string>() == entry.name) return entry.parse(doc);
  }
  scene_fields::refuse("stop.rule", "stop.rule must be " + rule_names() + ", got \"" +
                                        scene_fields::ascii_only(rule.get<std::string>()) + "\"");
}

}  // namespace jamflow
