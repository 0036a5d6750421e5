// Stop rule "static" (f = 0 only): no production at all. The run is the relaxation of the
// placement (FIRE, O'Hern's static protocol) and its result the pressure Pi of that relaxed
// packing; with stop.prepare the preparation flow runs first and the packing it leaves is
// FIRE-relaxed again (docs/analysis.md, "phi_c from the static pressure"). stop.max_iterations
// caps the relaxation that ends the run (relaxed.converged false when reached): its last growth
// stage; the earlier stages of a placement's relaxation get a tenth. At phi0 = 0.838, H = 200
// the default 2e5 is too few.
#include "jamflow/scene.hpp"
#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow::stop_rules {

namespace {

class StaticRule final : public StopRule {
 public:
  StaticRule(bool after_preparation, std::int64_t max_iterations)
      : m_after_preparation(after_preparation), m_max_iterations(max_iterations) {}
  const char* name() const override { return "static"; }
  nlohmann::json canonical_json() const override {
    // Each written only when set: {"rule": "static"} is the relaxed placement at the default cap.
    nlohmann::json stop = {{"rule", name()}};
    if (m_after_preparation) stop["prepare"] = true;
    if (m_max_iterations != k_default_fire_max_iterations) stop["max_iterations"] = m_max_iterations;
    return stop;
  }
  bool has_production() const override { return false; }
  bool relaxes_after_preparation() const override { return m_after_preparation; }
  std::int64_t relaxation_cap() const override { return m_max_iterations; }

 private:
  bool m_after_preparation;
  std::int64_t m_max_iterations;
};

}  // namespace

std::shared_ptr<const StopRule> parse_static(const nlohmann::json& doc) {
  scene_fields::refuse_unknown_keys(doc, {"rule", "prepare", "max_iterations"}, "stop.");
  bool after_preparation = false;
  if (doc.contains("prepare")) {
    if (!doc.at("prepare").is_boolean()) {
      scene_fields::refuse("stop.prepare", "stop.prepare must be true (run the preparation flow before the final FIRE "
                                           "relaxation) or false (the default: relax the placement only)");
    }
    after_preparation = doc.at("prepare").get<bool>();
  }
  std::int64_t max_iterations = k_default_fire_max_iterations;
  if (doc.contains("max_iterations")) {
    max_iterations = scene_fields::read_integer(doc, "max_iterations", "stop.max_iterations",
                                                SceneLimits::fire_iterations_min, SceneLimits::fire_iterations_max);
  }
  return std::make_shared<const StaticRule>(after_preparation, max_iterations);
}

}  // namespace jamflow::stop_rules
