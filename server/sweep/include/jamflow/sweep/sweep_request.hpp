// The sweep request of POST /v1/sweeps (schema/sweep.schema.json): validation and expansion
// into canonical scenes. Pure: no store, no I/O.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/search/f50_design.hpp"

namespace jamflow::sweep {

struct FcSearchRequest {
  // The fc_search options of a request: at most six (docs/api.md, "fc_search", says what each
  // costs and buys). f_c is f_50 over fresh seeds with its 95 % interval, run to ci by the
  // adaptive design of server/search (docs/analysis.md, "f_c as a measurement").
  // method: "f50", the one method (the slot a future one would take).
  // The design's options (ci, max_jobs; its force range is the kernel's, f_min 1e-9 to
  // SceneLimits::f_max) and the pool of fresh seeds it draws from (the request's seeds;
  // 1..max_jobs when none are given).
  search::DesignOptions design;
  std::vector<std::uint64_t> seed_pool;
  double mu_s = 0.1;  // the continuum estimate's mu_s (Eq:fc): the centre of the prior on f_50
  // Search jobs run with the classify stop rule (stop once the side of Q_th is settled; their
  // Q never enters the flux collapse); false: the full steady rule.
  bool classify = true;
  // What the search's f = 0 job runs. The search reads only Pi(phi0) from it: the FIRE-relaxed
  // plate pressure (relaxed.plate_pressure) that the family's preparation computes before any
  // flow. relaxation: the job stops after k_pi_job_production_time of production, so Pi costs
  // the preparation alone; static_run: it runs at f = 0 until the jammed rule fires (its static
  // plate pressure then also enters /pressure), which at H = 100 was 10 % of a search's
  // particle-steps and its first two minutes (docs/records/time-to-answer-notebook/notebook.md).
  enum class PiJob { relaxation, static_run };
  PiJob pi_job = PiJob::relaxation;
  // A search stored by the bisection method (removed 2026-12-25; stored_fc_search reads it): its
  // runs answer /fc through the f50 estimator, as a grid's do, and the driver never advances it.
  bool bisection_record = false;
};

// The API's name of the one search method.
inline constexpr const char* k_fc_search_method = "f50";

// The API's name of a PiJob: "relaxation" or "static_run".
inline const char* pi_job_name(FcSearchRequest::PiJob job) {
  return job == FcSearchRequest::PiJob::relaxation ? "relaxation" : "static_run";
}

// Production time of the search's f = 0 job under pi_job relaxation: one step is enough (its
// result carries relaxed.plate_pressure); a few keep its result's averages defined.
inline constexpr double k_pi_job_production_time = 1.0;

// An f = 0 run that ended within k_pi_job_production_time of the switch (an fc_search's f = 0
// job under pi_job relaxation) measured the preparation flow, not the packing at rest: /pressure
// and the continuum fit leave its plate pressure out (its relaxed.plate_pressure is still Pi).
// False for a NaN production_time (a result that does not say).
inline bool ended_at_the_switch(double f, double production_time) {
  return f == 0.0 && production_time <= k_pi_job_production_time;
}

struct SweepPlan {
  std::string name = "sweep";
  int priority = 0;
  int max_attempts = 3;
  nlohmann::json defaults = nlohmann::json::object();  // the other scene fields
  std::vector<std::uint64_t> seeds{1};
  std::optional<FcSearchRequest> fc_search;
  // pressure_jobs "static": every f = 0 job of the grid is stop.rule "static" (a FIRE
  // relaxation of the placement, no dynamics), whatever defaults.stop says (that is for f > 0).
  // "dynamic" (the default): f = 0 jobs take the defaults like any other.
  bool static_pressure_jobs = false;
  // Canonical scene texts to submit: the product phi0 x H x f x seeds for a grid; one f = 0
  // scene per (phi0, H) for an fc_search.
  std::vector<std::string> scenes;
};

// Validates the request and expands it. Throws InvalidRequest naming the field (dotted and
// indexed: "phi0[2]", "defaults.dt", "f_range.count") for any malformed, unknown or
// out-of-range value, and when the sweep would expand to more than max_jobs jobs.
SweepPlan parse_sweep_request(const nlohmann::json& request, std::int64_t max_jobs);

// The fc_search object `doc` of a request and its seeds (nullptr: none given); throws
// InvalidRequest naming "fc_search.<key>" or "seeds".
FcSearchRequest parse_fc_search(const nlohmann::json& doc, const nlohmann::json* seeds = nullptr);

// The fc_search options stored in a sweep's request (validated when it was submitted, read
// again); nullopt when it is not an fc_search. A search stored by the removed bisection method,
// or with options removed since (f_min, f_max), reads as FcSearchRequest::bisection_record or
// without them: an old store's searches still answer /fc.
std::optional<FcSearchRequest> stored_fc_search(const nlohmann::json& request);

// The canonical text of the scene defaults + {phi0, H, f, seed}; throws jamflow::SceneError.
std::string make_scene(const nlohmann::json& defaults, const nlohmann::json& phi0, const nlohmann::json& H,
                       const nlohmann::json& f, const nlohmann::json& seed);

// The values of a range (f_range, or a range item of phi0, H or f): count values from min to
// max inclusive, log or lin spaced. The one expansion: the CLI sends ranges unexpanded.
std::vector<double> expand_f_range(double min, double max, std::int64_t count, bool log_spacing);

}  // namespace jamflow::sweep
