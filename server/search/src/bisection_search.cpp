// The bisection f_c search: its state from the store's jobs, and its /fc answer.
#include "jamflow/search/bisection_search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "jamflow/scene.hpp"

namespace jamflow::search {

namespace {

// A job whose result gives its force a side of Q_th (a measurement or a classification).
// Why a finished run gave no answer: unstable, or its state and last error.
std::string why_unanswered(const JobPoint& p) {
  if (p.status == "unstable") return "unstable";
  return p.last_error.empty() ? store::job_state_name(p.state) : p.last_error;
}

// Every digit a double holds: replicas one unit in the last place apart stay apart.
std::string exact_number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", x);
  return text;
}

nlohmann::json opt(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

// The onset extrapolation beside the bisection's bracket: f_threshold with its 95 % interval.
nlohmann::json onset_json(const analysis::OnsetExtrapolation& fit) {
  if (!fit.ok) return {{"ok", false}, {"points", fit.points}, {"reason", fit.reason}};
  return {{"ok", true},          {"points", fit.points},       {"f_threshold", fit.f_threshold},
          {"f_low", fit.f_low},  {"f_high", fit.f_high},       {"f_zero", fit.f_zero},
          {"slope", fit.slope},  {"slope_err", fit.slope_err}, {"chi2_per_dof", fit.chi2_per_dof},
          {"reason", fit.reason}};
}

// fc_search.prep_force_factor: a preparation that is not "large enough to generate flow" well
// above f_c fails the series, once the bracket's lower end has climbed to within
// k_prep_force_margin of prep_force (or past it): the jobs would no longer switch down to f.
// A preparation above the scene's force limit fails the series too: no job could be submitted.
void fail_on_unfit_preparation(SeriesSearch& s, double factor) {
  if (!s.prep_force || (s.state != "run" && s.state != "converged")) return;
  const std::string what = " (prep_force = " + exact_number(*s.prep_force) +
                           " = fc_search.prep_force_factor x the f_estimate of the request's mu_s)";
  if (*s.prep_force > SceneLimits::f_max) {
    s.state = "failed";
    s.reason = "prep_force exceeds the scene's limit " + exact_number(SceneLimits::f_max) + what +
               ": fc_search.prep_force_factor must be at most " +
               exact_number(SceneLimits::f_max / (*s.prep_force / factor)) + " for this series (allowed [" +
               exact_number(sweep::k_prep_force_factor_min) + ", " + exact_number(sweep::k_prep_force_factor_max) +
               "])";
    return;
  }
  if (!s.step.f_low || *s.step.f_low * sweep::k_prep_force_margin < *s.prep_force) return;
  s.state = "failed";
  s.reason = "the bracket's lower end f_low = " + exact_number(*s.step.f_low) + " is at or above prep_force/" +
             exact_number(sweep::k_prep_force_margin) + what +
             ": the preparation flow is not large enough above f_c; " + "raise fc_search.prep_force_factor (allowed [" +
             exact_number(sweep::k_prep_force_factor_min) + ", " + exact_number(sweep::k_prep_force_factor_max) + "])";
}

nlohmann::json fraction_json(double f, const analysis::FlowingFraction& fraction) {
  return {{"f", f},
          {"runs", fraction.runs},
          {"flowing", fraction.flowing},
          {"fraction", fraction.fraction},
          {"interval", {fraction.low, fraction.high}}};
}

// The unsettled bracket ends that run on: [{f, max_time}].
nlohmann::json extending_json(const SeriesSearch& s) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [f, time] : s.extend) out.push_back({{"f", f}, {"max_time", time}});
  return out;
}

// f_50 where half the series' answered runs flow, with its 95 % profile interval.
nlohmann::json flowing_fit_json(const SeriesSearch& s) {
  const auto fit = analysis::fit_flowing_logistic(s.sides);
  return {{"ok", fit.ok},
          {"reason", fit.reason},
          {"runs", fit.runs},
          {"flowing", fit.flowing},
          {"f_50", fit.ok ? nlohmann::json(fit.f_50) : nlohmann::json(nullptr)},
          {"interval", fit.ok ? nlohmann::json({fit.f_low, fit.f_high}) : nlohmann::json(nullptr)},
          {"width", fit.ok ? nlohmann::json(fit.width) : nlohmann::json(nullptr)},
          {"bounded", fit.ok ? nlohmann::json(fit.bounded) : nlohmann::json(nullptr)}};
}

// The replicas of a converged series' ends; null until they are done (or when none were asked).
nlohmann::json replicas_json(const SeriesSearch& s) {
  if (!s.replicas_low || !s.replicas_high || !s.step.f_low || !s.step.f_high) return nullptr;
  const bool agree = s.replicas_low->flowing == 0 && s.replicas_high->flowing == s.replicas_high->runs;
  return {{"f_low", fraction_json(*s.step.f_low, *s.replicas_low)},
          {"f_high", fraction_json(*s.step.f_high, *s.replicas_high)},
          {"agree", agree}};
}

}  // namespace

std::vector<int> forces_per_series(const FcSearchRequest& request, std::size_t running, std::int64_t free_workers) {
  std::vector<int> out(running, 1);
  if (running == 0 || !request.forces_per_round) return out;
  if (*request.forces_per_round > 0) {
    std::fill(out.begin(), out.end(), *request.forces_per_round);
    return out;
  }
  // forces_per_round 0: share the free workers out, every series at least one force, the rest
  // round-robin (P-section within a series).
  std::int64_t spare = free_workers - static_cast<std::int64_t>(running);
  for (std::size_t k = 0; spare > 0; k = (k + 1) % running, --spare) {
    if (out[k] >= 16) break;
    ++out[k];
  }
  return out;
}

std::vector<double> unsettled_bracket_ends(const std::vector<const JobPoint*>& series, std::optional<double> f_low,
                                           std::optional<double> f_high) {
  std::vector<double> out;
  for (const auto& end : {f_low, f_high}) {
    if (!end) continue;
    for (const auto* p : series) {
      if (p->f == *end && p->unsettled()) {
        out.push_back(*end);
        break;
      }
    }
  }
  return out;
}

SearchState evaluate_search(const FcSearchRequest& request, const std::vector<JobPoint>& points, bool cancelled,
                            std::int64_t free_workers) {
  SearchState out;
  out.request = request;
  auto by_series = points_by_series(points);
  const sweep::ComputedSteps steps = computed_steps(points);
  out.jobs_used = steps.jobs;
  out.particle_steps_used = steps.particle_steps;
  out.preparation_particle_steps = steps.preparation_particle_steps;
  std::vector<std::vector<analysis::FluxPoint>> series_flux;
  std::vector<std::vector<const JobPoint*>> series_done;
  std::vector<std::vector<analysis::FluxPoint>> series_settled;
  for (const auto& [key, jobs] : by_series) {
    SeriesSearch s;
    s.phi0 = key.first;
    s.H = key.second;
    const double Q_th = analysis::flux_threshold(s.H);
    std::vector<analysis::FluxPoint> flux;
    std::vector<const JobPoint*> done_points;
    std::vector<analysis::FluxPoint> settled;  // Q measured by the steady rule: the onset fit's input
    bool pending = false;
    std::string failure;
    // The answer at a force: a full-rule run's (a confirmation's) before a classified one; of
    // several full-rule runs (an unsettled run and its extension) the longest (superseded_points).
    const std::set<const JobPoint*> superseded = superseded_points(jobs);
    std::string extension_trouble;  // an extension that failed: reported, it undoes nothing
    for (const auto* p : jobs) {
      if (p->pending()) {
        pending = true;
        s.in_flight_interpolated = s.in_flight_interpolated || p->interpolated;
        s.in_flight_final_round = s.in_flight_final_round || p->final_round;
      }
      if (p->f == 0.0) {
        if (p->state == store::JobState::done && p->Pi) s.Pi = p->Pi;
        if (p->state == store::JobState::failed || p->state == store::JobState::cancelled) {
          failure = "the f = 0 job " + std::to_string(p->id) + " that measures Pi(phi0) did not finish: " +
                    (p->last_error.empty() ? store::job_state_name(p->state) : p->last_error);
        }
        continue;
      }
      ++s.jobs;
      if (p->replica) {
        // Never in the bracket, read after it converged (below); a replica that failed is
        // reported there, it does not undo the answer.
        if (p->pending()) s.replica_f.push_back(p->f);  // reported while in flight
        if (p->answered()) s.sides.push_back({p->f, p->above_threshold(Q_th)});
        continue;
      }
      if (p->extension && p->pending()) s.extend.emplace_back(p->f, p->max_time);  // reported while in flight
      if (p->extension && !p->pending() && !p->answered()) {
        extension_trouble += " The extension job " + std::to_string(p->id) + " at f = " + exact_number(p->f) +
                             " to max_time " + exact_number(p->max_time) + " did not answer (" + why_unanswered(*p) +
                             "): the end stays unsettled.";
        continue;
      }
      if (p->answered()) {
        if (superseded.contains(p)) continue;
        flux.push_back({p->f, p->threshold_Q(), p->Q_err});
        s.sides.push_back({p->f, p->above_threshold(Q_th)});
        if (p->status == "flowing" && p->stop_reason == "steady") settled.push_back({p->f, p->Q, p->Q_err});
        done_points.push_back(p);
        ++out.forced_done;
        out.forced_particle_steps += p->particle_steps - p->preparation_particle_steps;
      } else if (!p->pending()) {
        failure = "the job " + std::to_string(p->id) + " at f = " + std::to_string(p->f) +
                  " did not finish: " + (p->last_error.empty() ? store::job_state_name(p->state) : p->last_error);
      }
    }
    if (s.Pi) s.f_estimate = analysis::continuum_fc(request.mu_s, *s.Pi, s.phi0, s.H);
    if (s.f_estimate && *s.Pi > 0.0 && request.prep_force_factor) {
      s.prep_force = *request.prep_force_factor * *s.f_estimate;
    }
    s.onset = analysis::extrapolate_onset(s.H, settled);
    const analysis::OnsetExtrapolation* onset = request.onset ? &s.onset : nullptr;
    if (cancelled) {
      s.state = "cancelled";
      s.reason = "the sweep was cancelled";
    } else if (!failure.empty()) {
      s.state = "failed";
      s.reason = failure;
    } else if (pending) {
      s.state = "waiting";
      s.reason = "jobs of this series are queued or running";
      if (!s.replica_f.empty()) s.reason += " (replicas of the converged bracket's ends among them)";
    } else if (!s.Pi) {
      s.state = "failed";
      s.reason = "the f = 0 result has no relaxed.plate_pressure";
    } else if (!(*s.Pi > 0.0)) {
      s.state = "failed";
      s.reason = "Pi(phi0) = " + std::to_string(*s.Pi) + " is not positive: phi0 is below jamming, so f_c = 0";
    } else {
      s.step = analysis::fc_search_step(request.options, s.H, *s.f_estimate, flux, 1, onset);
      s.state = s.step.state;
      s.reason = s.step.reason;
    }
    fail_on_unfit_preparation(s, request.prep_force_factor.value_or(1.0));
    if (s.state != "run" && s.state != "converged") {
      // Report the bracket so far even while waiting or after a failure.
      const auto crossing = analysis::critical_force(s.H, flux);
      if (s.step.state.empty()) {
        s.step.f_low = crossing.below;
        s.step.f_high = crossing.above;
        s.step.f_c = crossing.above;
      }
    }
    s.unsettled = unsettled_bracket_ends(done_points, s.step.f_low, s.step.f_high);
    s.reason += extension_trouble;
    out.series.push_back(std::move(s));
    series_flux.push_back(std::move(flux));
    series_done.push_back(std::move(done_points));
    series_settled.push_back(std::move(settled));
  }
  // Learn from what converged: mu_s = f_c rho_s phi0 H/(2 Pi) (Eq:fc) averaged over the series
  // that converged; a series still without a forced point takes its first bracket from it
  // instead of the requested mu_s. (Hook: a continuum-model fit, when one is available, would
  // supply this estimate instead.)
  double mu_s_sum = 0.0;
  int mu_s_count = 0;
  for (const auto& s : out.series) {
    if (s.state == "converged" && s.step.f_c && s.Pi && *s.Pi > 0.0) {
      mu_s_sum += *s.step.f_c * analysis::k_rho_s * s.phi0 * s.H / (2.0 * *s.Pi);
      ++mu_s_count;
    }
  }
  if (mu_s_count > 0) out.mu_s_learned = mu_s_sum / mu_s_count;
  // A second look at the series that run now, with their share of the free workers.
  std::vector<std::size_t> running;
  for (std::size_t k = 0; k < out.series.size(); ++k) {
    if (out.series[k].state == "run") running.push_back(k);
  }
  const std::vector<int> shares = forces_per_series(request, running.size(), free_workers);
  for (std::size_t r = 0; r < running.size(); ++r) {
    SeriesSearch& s = out.series[running[r]];
    const bool first_bracket = series_flux[running[r]].empty();
    if (first_bracket && out.mu_s_learned) {
      s.f_estimate = analysis::continuum_fc(*out.mu_s_learned, *s.Pi, s.phi0, s.H);
      s.mu_s_source = "learned";
    } else if (shares[r] == 1) {
      continue;
    }
    auto step = analysis::fc_search_step(request.options, s.H, *s.f_estimate, series_flux[running[r]], shares[r],
                                         request.onset ? &s.onset : nullptr);
    // A larger share that fails (its forces would pass max_jobs) keeps the first look's step of
    // one force: the search goes on with fewer forces, as when the workers are busy.
    if (step.state == "failed" && !first_bracket) continue;
    s.step = std::move(step);
    s.state = s.step.state;
    s.reason = s.step.reason;
    s.unsettled = unsettled_bracket_ends(series_done[running[r]], s.step.f_low, s.step.f_high);
    fail_on_unfit_preparation(s, request.prep_force_factor.value_or(1.0));
  }
  // Confirmation (confirm_f_c): a converged bracket whose f_high rests on a classified "above"
  // runs that force to the full steady rule before it is the answer.
  for (std::size_t k = 0; k < out.series.size() && request.classify && request.confirm_f_c; ++k) {
    SeriesSearch& s = out.series[k];
    if (s.state != "converged" || !s.step.f_high) continue;
    for (const auto* p : series_done[k]) {
      if (p->f != *s.step.f_high || !p->classified()) continue;
      s.state = "run";
      s.confirm_f = {p->f};
      s.step.next_f.clear();
      s.reason = "the bracket converged on f_high = " + std::to_string(p->f) + ", whose side the classify rule " +
                 "answered (job " + std::to_string(p->id) + "): it runs once more to the full steady rule";
      break;
    }
  }
  // Extension (extend_unsettled): a converged bracket end whose answer is an unsettled run (it
  // stopped by max_time while Q still drifted) runs on, as the same scene with twice its
  // max_time and the full steady rule, up to sweep::k_max_extension x the request's max_time; its
  // answer then replaces the unsettled one (the longest full run at a force is its answer).
  for (std::size_t k = 0; k < out.series.size() && request.extend_unsettled; ++k) {
    SeriesSearch& s = out.series[k];
    if (s.state != "converged" || !s.step.f_low || !s.step.f_high) continue;
    for (double end : unsettled_bracket_ends(series_done[k], s.step.f_low, s.step.f_high)) {
      for (const auto* p : series_done[k]) {
        if (p->f != end || !p->unsettled()) continue;
        const double longer_time = 2.0 * p->max_time;
        // Tried already (a run there at least that long exists, e.g. one that failed): not again.
        const bool tried = std::any_of(by_series[{s.phi0, s.H}].begin(), by_series[{s.phi0, s.H}].end(),
                                       [&](const JobPoint* q) { return q->f == end && q->max_time >= longer_time; });
        if (!tried && longer_time <= sweep::k_max_extension * request.max_time * (1.0 + 1e-12) &&
            longer_time <= jamflow::SceneLimits::time_max) {
          s.extend.emplace_back(end, longer_time);
        }
        break;
      }
    }
    if (s.extend.empty()) continue;
    s.state = "run";
    s.step.next_f.clear();
    s.reason = "the bracket converged, but";
    for (const auto& [f, time] : s.extend) {
      s.reason += " f = " + exact_number(f) +
                  " rests on a run stopped by max_time while Q still drifted: it runs on "
                  "to max_time " +
                  exact_number(time) + " (extend_unsettled);";
    }
    s.reason.pop_back();
  }
  // Replicas (replicas K): a converged bracket's ends run K more times to the full steady rule
  // with f moved up by 1..K units in the last place; then each end's flowing fraction, its own
  // run first. The bracket stays the search's.
  for (std::size_t k = 0; k < out.series.size() && request.replicas > 0; ++k) {
    SeriesSearch& s = out.series[k];
    if (s.state != "converged" || !s.step.f_low || !s.step.f_high) continue;
    const double threshold = analysis::flux_threshold(s.H);
    std::map<double, const JobPoint*> replica_at;  // every replica job of the series, any state
    for (const auto* p : by_series[{s.phi0, s.H}]) {
      if (p->replica) replica_at[p->f] = p;
    }
    std::string unanswered;
    auto end_fraction = [&](double end) {
      int runs = 0, flowing = 0;
      // The end's own run: the one the bracket rests on (classified or full; a classified run a
      // confirmation superseded is not in series_done).
      for (const auto* p : series_done[k]) {
        if (p->f != end) continue;
        runs = 1;
        flowing = p->above_threshold(threshold) ? 1 : 0;
        break;
      }
      // Up by 1..K units in the last place; down from an end at f_max (a scene refuses more).
      const double up = std::numeric_limits<double>::infinity();
      double top = end;
      for (int r = 0; r < request.replicas; ++r) top = std::nextafter(top, up);
      const double direction = top <= request.options.f_max ? up : 0.0;
      double f = end;
      for (int r = 1; r <= request.replicas; ++r) {
        f = std::nextafter(f, direction);
        const auto it = replica_at.find(f);
        if (it == replica_at.end()) {
          s.replica_f.push_back(f);
          continue;
        }
        const JobPoint& p = *it->second;
        if (!p.answered()) {  // failed, cancelled or unstable: reported, not counted
          unanswered += (unanswered.empty() ? "" : "; ") + std::string("job ") + std::to_string(p.id) +
                        " at f = " + exact_number(f) + ": " + why_unanswered(p);
          continue;
        }
        ++runs;
        if (p.above_threshold(threshold)) ++flowing;
      }
      return analysis::flowing_fraction(flowing, runs);
    };
    const auto low = end_fraction(*s.step.f_low);
    const auto high = end_fraction(*s.step.f_high);
    if (!s.replica_f.empty()) {
      s.state = "run";
      s.step.next_f.clear();
      s.reason = "the bracket converged: its ends run " + std::to_string(request.replicas) +
                 " more times to the full steady rule, f moved up by 1.." + std::to_string(request.replicas) +
                 " units in the last place (replicas)";
      continue;
    }
    s.replicas_low = low;
    s.replicas_high = high;
    if (!unanswered.empty()) s.reason += "; replicas without an answer, left out of the fractions: " + unanswered;
  }
  // Onset probes for the series that run on a bracket: steady-rule runs well above it, counted
  // by their rule (a search's other runs take the classify rule; in a steady search every run
  // above the bracket counts, and is settled anyway).
  for (std::size_t k = 0; k < out.series.size() && request.onset; ++k) {
    SeriesSearch& s = out.series[k];
    if (s.state != "run" || !s.step.f_low || !s.step.f_high || !s.confirm_f.empty() || !s.replica_f.empty() ||
        !s.extend.empty()) {
      continue;
    }
    int probes_done = 0;
    for (const auto* p : by_series[{s.phi0, s.H}]) {
      if (p->f > *s.step.f_high && p->stop_rule == "steady") ++probes_done;
    }
    s.probe_f =
        analysis::onset_probe_forces(s.onset, *s.step.f_low, *s.step.f_high, probes_done, request.options.rel_tol);
  }
  // From the series' final states (confirmation, extension and replicas set "run"; the second
  // look or the preparation check may have failed one).
  const bool any_running = std::any_of(out.series.begin(), out.series.end(),
                                       [](const SeriesSearch& s) { return s.state == "waiting" || s.state == "run"; });
  const bool any_failed =
      std::any_of(out.series.begin(), out.series.end(), [](const SeriesSearch& s) { return s.state == "failed"; });
  if (cancelled) {
    out.state = "cancelled";
  } else if (any_running) {
    out.state = "running";
  } else {
    out.state = any_failed ? "failed" : "converged";
  }
  return out;
}

nlohmann::json search_json(const SearchState& state) {
  nlohmann::json series = nlohmann::json::array();
  for (const auto& s : state.series) {
    series.push_back(
        {{"phi0", s.phi0},
         {"H", s.H},
         {"state", s.state},
         {"f_estimate", opt(s.f_estimate)},
         {"Pi", opt(s.Pi)},
         {"prep_force", opt(s.prep_force)},
         {"f_low", opt(s.step.f_low)},
         {"f_high", opt(s.step.f_high)},
         {"f_c", s.state == "converged" ? opt(s.step.f_c) : opt(s.step.f_high)},
         {"jobs", s.jobs},
         {"unsettled", s.unsettled},
         {"mu_s_source", s.mu_s_source},
         {"reason", s.reason},
         {"onset", onset_json(s.onset)},
         {"onset_placed", s.step.onset_placed},
         {"onset_probes", s.probe_f},
         {"confirming", s.confirm_f},
         {"replicating", s.replica_f},
         {"extending", extending_json(s)},
         {"replicas", replicas_json(s)},
         {"flowing_fit", flowing_fit_json(s)},
         {"interpolated", s.state == "run" ? s.step.interpolated : s.state == "waiting" && s.in_flight_interpolated},
         {"final_round", s.state == "run" ? s.step.final_round && state.request.classify && state.request.confirm_f_c
                                          : s.state == "waiting" && s.in_flight_final_round}});
  }
  const std::int64_t grid_jobs =
      analysis::uniform_grid_jobs(state.request.options) * static_cast<std::int64_t>(state.series.size());
  nlohmann::json grid_steps = nullptr;
  if (state.forced_done > 0) {
    grid_steps = static_cast<double>(grid_jobs) * static_cast<double>(state.forced_particle_steps) /
                     static_cast<double>(state.forced_done) +
                 static_cast<double>(state.preparation_particle_steps);
  }
  return {{"state", state.state},
          {"rel_tol", state.request.options.rel_tol},
          {"mu_s", state.request.mu_s},
          {"classify", state.request.classify},
          {"confirm_f_c", state.request.confirm_f_c},
          {"replicas", state.request.replicas},
          {"extend_unsettled", state.request.extend_unsettled},
          {"onset", state.request.onset},
          {"pi_job", pi_job_name(state.request.pi_job)},
          {"prep_force_factor", opt(state.request.prep_force_factor)},
          {"placement", analysis::fc_placement_name(state.request.options.placement)},
          {"mu_s_learned", opt(state.mu_s_learned)},
          {"forces_per_round",
           state.request.forces_per_round ? nlohmann::json(*state.request.forces_per_round) : nlohmann::json(nullptr)},
          {"series", series},
          {"jobs_used", state.jobs_used},
          {"particle_steps_used", state.particle_steps_used},
          {"uniform_grid_jobs", grid_jobs},
          {"uniform_grid_particle_steps", grid_steps}};
}

}  // namespace jamflow::search
