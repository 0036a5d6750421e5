// Stop rule "fixed": production runs for stop.time (stop_reason "fixed_time"); the window is
// not judged (no steady test, no classifier, never "unsettled").
#include "jamflow/scene.hpp"
#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow::stop_rules {

namespace {

class FixedRule final : public StopRule {
 public:
  explicit FixedRule(double time) : m_time(time) {}
  const char* name() const override { return "fixed"; }
  nlohmann::json canonical_json() const override {
    return {{"rule", name()}, {"time", scene_fields::canonical_number(m_time)}};
  }
  double production_time_limit() const override { return m_time; }

 private:
  double m_time;
};

}  // namespace

std::shared_ptr<const StopRule> parse_fixed(const nlohmann::json& doc) {
  scene_fields::refuse_unknown_keys(doc, {"rule", "time"}, "stop.");
  if (!doc.contains("time")) {
    scene_fields::refuse("stop.time", "stop.time is required for the fixed rule, in (0, 1e9]");
  }
  return std::make_shared<const FixedRule>(
      scene_fields::read_in_range(doc, "time", "stop.time", 0.0, SceneLimits::time_max, true));
}

}  // namespace jamflow::stop_rules
