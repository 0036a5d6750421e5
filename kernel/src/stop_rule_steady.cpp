// Stop rule "steady": the run ends when the averaging window is steady (stop_rules.hpp,
// is_steady: no drift, SE / |<Q>| below rel_tol) and its x-momentum balance closes to
// balance_tol; the threshold classifier's first settled side is recorded, and ends nothing.
#include "scene_fields.hpp"
#include "stop_rule_rules.hpp"

namespace jamflow::stop_rules {

namespace {

class SteadyRule final : public StopRule {
 public:
  explicit SteadyRule(WindowTolerances tolerances) : m_tolerances(tolerances) {}
  const char* name() const override { return "steady"; }
  nlohmann::json canonical_json() const override {
    nlohmann::json stop = {{"rule", name()}};
    write_window_tolerances(m_tolerances, stop);
    return stop;
  }
  const WindowTolerances* window_tolerances() const override { return &m_tolerances; }

 private:
  WindowTolerances m_tolerances;
};

}  // namespace

WindowTolerances read_window_tolerances(const nlohmann::json& doc, const std::set<std::string>& more_keys) {
  std::set<std::string> allowed = {"rule", "rel_tol", "balance_tol"};
  allowed.insert(more_keys.begin(), more_keys.end());
  scene_fields::refuse_unknown_keys(doc, allowed, "stop.");
  WindowTolerances tolerances;
  if (doc.contains("rel_tol")) {
    tolerances.rel_tol = scene_fields::read_in_range(doc, "rel_tol", "stop.rel_tol", 1e-4, 0.5, false);
  }
  if (doc.contains("balance_tol")) {
    tolerances.balance_tol = scene_fields::read_in_range(doc, "balance_tol", "stop.balance_tol", 1e-4, 0.5, false);
  }
  return tolerances;
}

void write_window_tolerances(const WindowTolerances& tolerances, nlohmann::json& stop) {
  stop["rel_tol"] = scene_fields::canonical_number(tolerances.rel_tol);
  stop["balance_tol"] = scene_fields::canonical_number(tolerances.balance_tol);
}

std::shared_ptr<const StopRule> parse_steady(const nlohmann::json& doc) {
  return std::make_shared<const SteadyRule>(read_window_tolerances(doc, {}));
}

}  // namespace jamflow::stop_rules
