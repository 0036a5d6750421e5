// The sweep request of POST /v1/sweeps (schema/sweep.schema.json): validation and expansion
// into canonical scenes. Pure: no store, no I/O.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/search/f50_design.hpp"

namespace jamflow::sweep {

struct FcSearchRequest {
  // f50 (the default): f_c is f_50 over fresh seeds with its 95 % interval, run to fc_search.ci
  // by the adaptive design of server/search (docs/analysis.md, "f_c as a measurement").
  // bisection: one seed's bracket narrowed to rel_tol, as before; any of its own keys (rel_tol,
  // bracket_factor, confirm_f_c, extend_unsettled, forces_per_round, onset, placement, replicas,
  // prep_force_factor) selects it when method is not given.
  enum class Method { f50, bisection };
  Method method = Method::f50;
  // The f50 design's options (ci, max_jobs, f_min, f_max) and the pool of fresh seeds it draws
  // from (the request's seeds; 1..max_jobs when none are given).
  search::DesignOptions design;
  std::vector<std::uint64_t> seed_pool;
  analysis::FcSearchOptions options;
  double mu_s = 0.1;
  // Search jobs run with the classify stop rule (stop once the side of Q_th is settled; their
  // Q never enters the flux collapse); false: the full steady rule.
  bool classify = true;
  // With classify: when the search converges on a force f_high (f_c) whose side the classify
  // rule answered "above", that force runs once more to the full steady rule (the job the plain
  // search runs there) and the search goes on from that run's side. Every misclassification
  // measured was an early "above" on a run that arrested later (docs/records/time-to-answer-notebook/notebook.md), so
  // f_c rests on a full run; a "below" answer at f_low is trusted (none was wrong). false: f_c
  // may rest on a classified run.
  bool confirm_f_c = true;
  // Replicas of the converged bracket's ends: K more full steady-rule runs at each of f_low and
  // f_high, with f moved up by 1..K units in the last place (the same physics; another sample of
  // the chaotic trajectory), whose flowing fraction /fc reports beside the bracket. Near f_c a
  // bracket end is a coin flip at H = 50-100 (docs/records/time-to-answer-notebook/notebook.md): this is what it costs
  // to know. 0 (the default): none. They never move the bracket.
  int replicas = 0;
  // A converged bracket end resting on an unsettled run (stopped by max_time while Q still
  // drifted) is not trusted: that scene runs on, from the start, to twice its max_time with the
  // full steady rule (the same trajectory, longer), at most up to k_max_extension x the
  // request's max_time, and its answer replaces the unsettled one. false: the bracket is only
  // marked (series.unsettled).
  bool extend_unsettled = true;
  // The request's production-time cap (defaults.max_time, else the kernel's scene default): the
  // base of the extensions. Read from the request, not an option.
  double max_time = Scene{}.max_time;
  // Forces submitted per round and series; nullopt: one (bisection in log f, the forces the
  // plain search tries as long as the runs' sides agree; docs/records/time-to-answer-notebook/notebook.md measured
  // P-section within a series to cost particle-steps and to move f_c to another crossing where
  // Q(f) is not monotone); 0: as many as there are free workers, shared among the series.
  std::optional<int> forces_per_round;
  // Onset extrapolation (analysis::extrapolate_onset): run up to two steady-rule probes well above the
  // bracket and place a round's forces inside the fit's interval when it cuts the bracket.
  // Off by default until it is shown to pay (docs/records/time-to-answer-notebook/notebook.md); false: plain P-section.
  bool onset = false;
  // What the search's f = 0 job runs. The search reads only Pi(phi0) from it: the FIRE-relaxed
  // plate pressure (relaxed.plate_pressure) that the family's preparation computes before any
  // flow. relaxation: the job stops after k_pi_job_production_time of production, so Pi costs
  // the preparation alone; static_run: it runs at f = 0 until the jammed rule fires (its static
  // plate pressure then also enters /pressure), which at H = 100 was 10 % of a search's
  // particle-steps and its first two minutes (docs/records/time-to-answer-notebook/notebook.md).
  enum class PiJob { relaxation, static_run };
  PiJob pi_job = PiJob::relaxation;
  // The preparation flow of the forced jobs, as a multiple K of the series' continuum estimate:
  // prep_force = K f_est, f_est = 2 mu_s Pi/(rho_s phi0 H) with the request's mu_s (Eq:fc; not
  // the learned one, so a series' family never changes). nullopt (the default): the scene's
  // prep_force (0.05/H, some 20 f_c). The paper only asks for "an external force large enough
  // to generate flow"; a gentler one carries less momentum into the switch, so the deceleration
  // after it is shorter (docs/records/time-to-answer-notebook/notebook.md, "Gentle preparation"). A series whose
  // bracket climbs to f_low >= prep_force/k_prep_force_margin fails: the preparation was not large.
  std::optional<double> prep_force_factor;
};

inline const char* method_name(FcSearchRequest::Method method) {
  return method == FcSearchRequest::Method::f50 ? "f50" : "bisection";
}

// fc_search.prep_force_factor's range, and how far above f_c the preparation must stay.
inline constexpr double k_prep_force_factor_min = 2.0;
inline constexpr double k_prep_force_factor_max = 1000.0;
inline constexpr double k_prep_force_margin = 2.0;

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

// fc_search.replicas is at most this: each replica is a full run near f_c, the costliest kind.
inline constexpr int k_max_replicas = 8;
// An unsettled bracket end runs on to at most this multiple of the request's max_time.
inline constexpr double k_max_extension = 4.0;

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
// again), its defaults.max_time as FcSearchRequest::max_time; nullopt when it is not an fc_search.
std::optional<FcSearchRequest> stored_fc_search(const nlohmann::json& request);

// The canonical text of the scene defaults + {phi0, H, f, seed}; throws jamflow::SceneError.
std::string make_scene(const nlohmann::json& defaults, const nlohmann::json& phi0, const nlohmann::json& H,
                       const nlohmann::json& f, const nlohmann::json& seed);

// The values of a range (f_range, or a range item of phi0, H or f): count values from min to
// max inclusive, log or lin spaced. The one expansion: the CLI sends ranges unexpanded.
std::vector<double> expand_f_range(double min, double max, std::int64_t count, bool log_spacing);

}  // namespace jamflow::sweep
