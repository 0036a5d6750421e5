// Stop rule "classify": the steady rule, and an earlier stop (stop_reason "classified") as soon
// as the side of Q_th = 1e-4 H^2 on which the steady Q lies is statistically settled
// (stop_rules.hpp, classify_against_threshold); for f_c searches. stop_on "below": only a
// settled "below" ends the run; an "above" verdict is recorded (the result's classification)
// and the steady rule ends the run, as a steady-rule run of the same scene would (the f_c search
// asks for it on the force whose answer ends its bisection, docs/analysis.md).
#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow::stop_rules {

namespace {

class ClassifyRule final : public StopRule {
 public:
  ClassifyRule(WindowTolerances tolerances, bool stop_on_below_only)
      : m_tolerances(tolerances), m_stop_on_below_only(stop_on_below_only) {}
  const char* name() const override { return "classify"; }
  nlohmann::json canonical_json() const override {
    nlohmann::json stop = {{"rule", name()}};
    write_window_tolerances(m_tolerances, stop);
    // Written only when not the default, so the identity of every earlier classify scene stays.
    if (m_stop_on_below_only) stop["stop_on"] = "below";
    return stop;
  }
  const WindowTolerances* window_tolerances() const override { return &m_tolerances; }
  bool stops_on_side(ThresholdSide side) const override {
    return !m_stop_on_below_only || side == ThresholdSide::below;
  }

 private:
  WindowTolerances m_tolerances;
  bool m_stop_on_below_only;
};

}  // namespace

std::shared_ptr<const StopRule> parse_classify(const nlohmann::json& doc) {
  const WindowTolerances tolerances = read_window_tolerances(doc, {"stop_on"});
  bool stop_on_below_only = false;
  if (doc.contains("stop_on")) {
    const nlohmann::json& sides = doc.at("stop_on");
    if (!sides.is_string() || (sides != "either" && sides != "below")) {
      scene_fields::refuse("stop.stop_on", "stop.stop_on must be \"either\" (the default: a settled \"above\" or "
                                           "\"below\" ends the run) or \"below\" (only a settled \"below\" does)");
    }
    stop_on_below_only = sides == "below";
  }
  return std::make_shared<const ClassifyRule>(tolerances, stop_on_below_only);
}

}  // namespace jamflow::stop_rules
