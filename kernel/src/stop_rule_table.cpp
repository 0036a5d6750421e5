// The table of stop rules, found by name: the one place a new rule is listed.
#include "jamflow/stop_rule.hpp"

#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow {

const std::vector<StopRuleEntry>& stop_rule_table() {
  static const std::vector<StopRuleEntry> table = {
      {"steady", stop_rules::parse_steady},
      {"fixed", stop_rules::parse_fixed},
      {"classify", stop_rules::parse_classify},
      {"static", stop_rules::parse_static},
  };
  return table;
}

namespace {

// "steady", "fixed", "classify" or "static": the table's names for messages.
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
