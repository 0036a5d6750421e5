// The jobs of a sweep (and of the sweeps an fc_search made for it) as analysis-ready points.
#pragma once

#include <cmath>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/store/job_store.hpp"

namespace jamflow::sweep {

// One job: its scene coordinates, state, and the result fields the analysis reads.
struct JobPoint {
  std::int64_t id = 0;
  store::JobState state = store::JobState::queued;
  double phi0 = 0.0, H = 0.0, f = 0.0;  // as requested (the scene)
  // The packing fraction N realises, pi N (1 + s^2)/(8 L H): the result's phi0 (the paper's
  // definition); the scene's phi0 until a result exists.
  double phi0_realised = 0.0;
  std::uint64_t seed = 0;
  std::string stop_rule;  // the scene's stop.rule (the kernel's default when the scene leaves it out)
  bool has_result = false;
  std::string status;       // the result's: flowing, below_threshold, unsettled, jammed, unstable
  std::string stop_reason;  // the result's; "classified": Q is a side, not a measurement
  double drift = 0.0;       // the result's relative drift of Q across its window (0 when absent)
  bool classified() const { return stop_reason == "classified"; }
  bool unsettled() const { return status == "unsettled"; }
  // The Q the f_c rule reads: 0 for a jammed run (the jammed rule fired: it arrested, whatever
  // its window mean, which may still hold the flow decaying before the arrest), else Q.
  double threshold_Q() const { return status == "jammed" ? 0.0 : Q; }
  // The f_c rule's side: above Q_th (flowing), as the bracket, the replicas' fractions and
  // flowing_fit count it.
  bool above_threshold(double Q_th) const { return threshold_Q() > Q_th; }
  double Q = 0.0, Q_err = 0.0;
  double P = 0.0, P_err = 0.0;            // plate_pressure of the production run
  double production_time = std::nan("");  // the result's; NaN when it does not say
  std::optional<double> Pi;               // relaxed.plate_pressure: Pi(phi0) of the family
  std::string family_hash;
  std::string last_error;
  bool pending() const { return state == store::JobState::queued || state == store::JobState::running; }
  // Finished with a usable result: done, and not unstable.
  bool answered() const { return state == store::JobState::done && has_result && status != "unstable"; }
  // A replica of a converged bracket's end (a stored bisection search's fc_search.replicas: its
  // child sweep's force says so). Runs of the same seed one unit in the last place away: /fc's
  // grid rule and a grid's f50 leave it out; a record's search reads it as a run of its seed.
  bool replica = false;
  double max_time = Scene{}.max_time;  // the scene's production-time cap
};

// A sweep as the client sees it: the sweep itself and, for an fc_search, its child sweeps.
// NOLINTNEXTLINE(bugprone-exception-escape): its members' moves do not throw (json's is noexcept)
struct SweepGroup {
  store::SweepInfo root;
  nlohmann::json request;  // the root's request document
  std::vector<store::SweepInfo> children;
  std::optional<std::int64_t> parent;  // set when root is itself a child of an fc_search
  bool fc_search() const { return request.is_object() && request.contains("fc_search"); }
};

// The parent id an fc_search child sweep records in its request; nullopt for client sweeps.
std::optional<std::int64_t> parent_of(const store::SweepInfo& sweep);
// nullopt for an unknown id. Reads the root and its children (an index lookup), never every sweep.
std::optional<SweepGroup> load_group(store::JobStore& store, std::int64_t sweep_id);
// The groups of one listing (JobStore::list_sweeps), in its order: every sweep that is no child,
// with its children when it is an fc_search. Linear in the listing; reads nothing more.
std::vector<SweepGroup> sweep_groups(std::vector<store::SweepInfo> sweeps);
// Every job of the group, each once, with its point, round by round as the search submitted
// them: the root sweep, then its children in the order they were made, each in its own order.
std::vector<JobPoint> load_points(store::JobStore& store, const SweepGroup& group);
JobPoint to_point(const store::JobInfo& job);
// The points of each (phi0, H), in the order of `points`.
std::map<std::pair<double, double>, std::vector<const JobPoint*>> points_by_series(const std::vector<JobPoint>& points);
// The finished points of one series that do not answer at their force (and seed), because
// another run there does: a full-rule run's answer comes before a classified one's, and of
// several full-rule runs (an unsettled run and its extension, a stored bisection search's: the
// same trajectory run on) the one with the longest max_time, then the longest production time.
// Replicas (JobPoint::replica) are left out of the ranking.
std::set<const JobPoint*> superseded_points(const std::vector<const JobPoint*>& series);

// The forces (f_low, f_high) of a grid's bracket that rest on an unsettled run (stopped by
// max_time while Q still drifted): /fc lists them beside the bracket.
std::vector<double> unsettled_bracket_ends(const std::vector<const JobPoint*>& series, std::optional<double> f_low,
                                           std::optional<double> f_high);

// The (phi0, H, f) of every replica an fc_search's child sweeps submitted (their request's
// forces with "replica": true; fc_search.replicas): runs that never enter an f_c bracket.
std::set<std::tuple<double, double, double>> replica_forces(const SweepGroup& group);

}  // namespace jamflow::sweep
