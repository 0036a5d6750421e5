// The bisection f_c search (fc_search method "bisection"): one seed's bracket narrowed to
// rel_tol, its state recomputed from the store's jobs (docs/analysis.md, docs/api.md).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::search {

using sweep::FcSearchRequest;
using sweep::JobPoint;

struct SeriesSearch {
  double phi0 = 0.0, H = 0.0;
  std::string state;  // waiting, run, converged, failed, cancelled
  std::optional<double> Pi, f_estimate;
  // The forced jobs' preparation flow under FcSearchRequest::prep_force_factor (K f_est with the
  // request's mu_s); nullopt: the scene's own prep_force.
  std::optional<double> prep_force;
  analysis::FcSearchStep step;
  int jobs = 0;  // forced jobs (f > 0)
  std::string reason;
  // The forces of the bracket's ends whose run stopped by max_time while Q still drifted.
  std::vector<double> unsettled;
  // Which mu_s gave f_estimate: "request", or "learned" from the series that converged.
  std::string mu_s_source = "request";
  // sqrt(Q) against f on the settled runs with Q >= 10 Q_th, extrapolated to Q_th.
  analysis::OnsetExtrapolation onset;
  // Forces above the bracket this round runs to the steady rule for the onset fit (probes).
  std::vector<double> probe_f;
  // The converged f_high this round runs to the full steady rule, because the classify rule
  // answered it (FcSearchRequest::confirm_f_c); empty otherwise.
  std::vector<double> confirm_f;
  // Replicas (FcSearchRequest::replicas) of a converged bracket's ends: the forces this round
  // runs (f moved up by 1..K units in the last place), and once they are done the flowing
  // fraction at each end, the end's own run counted as the first.
  std::vector<double> replica_f;
  std::optional<analysis::FlowingFraction> replicas_low, replicas_high;
  // Every answered forced run's side of Q_th as the f_c rule counts it (the bracket's runs, the
  // onset probes, the replicas; a superseded run's answer is its successor's): the input of the
  // series' flowing_fit (analysis::fit_flowing_logistic), fitted when /fc is answered.
  std::vector<analysis::SideSample> sides;
  // Unsettled bracket ends this round runs on (extend_unsettled): (f, the longer max_time);
  // while they run, their forces (state waiting).
  std::vector<std::pair<double, double>> extend;
  // The round in flight (state waiting): placed by interpolation, and the closing round; read
  // from the child sweep's force entries of the queued or running forces.
  bool in_flight_interpolated = false;
  bool in_flight_final_round = false;
};

struct SearchState {
  std::string state;  // running, converged, failed, cancelled
  FcSearchRequest request;
  std::vector<SeriesSearch> series;
  std::int64_t jobs_used = 0;
  // Each job's particle-steps after the switch, plus each family's preparation once.
  std::int64_t particle_steps_used = 0;
  std::int64_t preparation_particle_steps = 0;  // the families' preparations, once each
  std::int64_t forced_done = 0;
  std::int64_t forced_particle_steps = 0;  // after the switch, over the forced jobs done
  // mu_s = f_c rho_s phi0 H/(2 Pi) (Eq:fc) averaged over the converged series; nullopt if none.
  std::optional<double> mu_s_learned;
};

// Pure: the state of every (phi0, H) series of a search from its jobs. `free_workers`: workers
// alive and not busy with a queued or running job; a round gives each series that runs its
// forces (forces_per_series).
SearchState evaluate_search(const FcSearchRequest& request, const std::vector<JobPoint>& points, bool cancelled,
                            std::int64_t free_workers = 1);
// The forces per round for each of `running` series that run now, given the free workers:
// one each by default (bisection: every series' rounds run side by side, so a sweep of series
// keeps every worker busy); forces_per_round P >= 1: P each; forces_per_round 0: the free
// workers shared out, at least one each (P-section within a series).
std::vector<int> forces_per_series(const FcSearchRequest& request, std::size_t running, std::int64_t free_workers);
// The forces (f_low, f_high) of a bracket that rest on an unsettled run.
std::vector<double> unsettled_bracket_ends(const std::vector<const JobPoint*>& series, std::optional<double> f_low,
                                           std::optional<double> f_high);
nlohmann::json search_json(const SearchState& state);

}  // namespace jamflow::search
