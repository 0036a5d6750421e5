// The adaptive design: expected-variance placement, fresh seeds, and the stop rule.
#include "jamflow/search/f50_design.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <stdexcept>

namespace jamflow::search {

namespace {

constexpr int k_candidates = 41;
// The forces already in flight or chosen that a new force is placed beside (2^(n+1) outcomes).
constexpr std::size_t k_context = 3;

std::string number_text(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", x);
  return text;
}

double round_significant(double f) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", f);
  return std::strtod(text, nullptr);
}

}  // namespace

void validate(const DesignOptions& options) {
  if (!(options.ci >= k_ci_min && options.ci <= k_ci_max)) {
    throw std::invalid_argument("ci must be in [" + number_text(k_ci_min) + ", " + number_text(k_ci_max) + "], got " +
                                number_text(options.ci));
  }
  if (options.max_jobs < 2) throw std::invalid_argument("max_jobs must be at least 2");
  if (!(options.f_min > 0.0) || !(options.f_max > options.f_min) || !std::isfinite(options.f_max)) {
    throw std::invalid_argument("f_min and f_max must satisfy 0 < f_min < f_max");
  }
  const double w_high = analysis::F50Prior{}.w_high;
  if (!(options.w_low > 0.0 && options.w_low < w_high)) {
    throw std::invalid_argument("w_low must be in (0, " + number_text(w_high) + "), got " + number_text(options.w_low));
  }
}

const char* phase_name(Phase phase) {
  switch (phase) {
    case Phase::run: return "run";
    case Phase::waiting: return "waiting";
    case Phase::converged: return "converged";
    case Phase::stopped: return "stopped";
  }
  return "unknown";
}

std::vector<double> place_forces(const analysis::F50Posterior& posterior, std::span<const double> pending_ln_f,
                                 int count, double ln_f_min, double ln_f_max) {
  const double reach = 2.0 * posterior.w_median();
  const double low = std::max({posterior.ln_f50_quantile(0.001) - reach, ln_f_min, posterior.prior().ln_f_low});
  const double high = std::min({posterior.ln_f50_quantile(0.999) + reach, ln_f_max, posterior.prior().ln_f_high});
  std::vector<double> context(pending_ln_f.begin(), pending_ln_f.end());
  std::vector<double> out;
  for (int j = 0; j < count; ++j) {
    std::vector<double> beside(context.end() - static_cast<std::ptrdiff_t>(std::min(context.size(), k_context)),
                               context.end());
    std::vector<double> candidates(k_candidates);
    for (int c = 0; c < k_candidates; ++c)
      candidates[c] = high > low ? low + (high - low) * c / (k_candidates - 1) : low;
    const auto variance = posterior.expected_variances(beside, candidates);
    const double best_x =
        candidates[static_cast<std::size_t>(std::min_element(variance.begin(), variance.end()) - variance.begin())];
    const double f = std::clamp(round_significant(std::exp(best_x)), std::exp(ln_f_min), std::exp(ln_f_max));
    out.push_back(f);
    context.push_back(std::log(f));
  }
  return out;
}

Round next_round(const DesignOptions& options, const SeriesRuns& series, std::span<const std::uint64_t> seed_pool,
                 int free_slots) {
  Round out;
  auto prior = analysis::prior_around(series.f_estimate, options.f_min, options.f_max);
  prior.w_low = options.w_low;
  const analysis::F50Posterior posterior(series.answered, prior);
  out.estimate = posterior.estimate();
  const auto& e = out.estimate;
  const bool in_flight = !series.pending_f.empty();
  if (e.ok && e.bounded && e.flowing > 0 && e.flowing < e.runs && e.half_width <= options.ci) {
    out.phase = in_flight ? Phase::waiting : Phase::converged;
    out.reason = "the 95 % interval's half-width " + number_text(e.half_width) +
                 " is at most ci = " + number_text(options.ci) + (in_flight ? "; runs in flight finish first" : "");
    return out;
  }
  const int used = static_cast<int>(series.answered.size() + series.pending_f.size()) + series.unanswered;
  const std::string short_of =
      e.ok ? "the half-width is " + number_text(e.half_width) + " > ci = " + number_text(options.ci)
           : std::string("no run has answered");
  if (used >= options.max_jobs) {
    out.phase = in_flight ? Phase::waiting : Phase::stopped;
    out.reason = "max_jobs = " + std::to_string(options.max_jobs) + " reached; " + short_of;
    return out;
  }
  const std::set<std::uint64_t> taken(series.seeds_used.begin(), series.seeds_used.end());
  std::vector<std::uint64_t> fresh;
  const int slots = std::min(std::max(free_slots, in_flight ? 0 : 1), options.max_jobs - used);
  for (auto seed : seed_pool) {
    if (static_cast<int>(fresh.size()) >= slots) break;
    if (!taken.contains(seed)) fresh.push_back(seed);
  }
  if (fresh.empty()) {
    const bool exhausted = slots > 0;
    out.phase = in_flight ? Phase::waiting : Phase::stopped;
    out.reason = exhausted ? "every seed of the pool (" + std::to_string(seed_pool.size()) + ") has run; " + short_of
                           : "runs in flight; no worker free for another";
    return out;
  }
  std::vector<double> pending_ln_f;
  for (double f : series.pending_f) pending_ln_f.push_back(std::log(f));
  const auto forces = place_forces(posterior, pending_ln_f, static_cast<int>(fresh.size()), std::log(options.f_min),
                                   std::log(options.f_max));
  for (std::size_t k = 0; k < forces.size(); ++k) out.runs.emplace_back(forces[k], fresh[k]);
  out.phase = Phase::run;
  out.reason = short_of + ": " + std::to_string(forces.size()) + " more run" + (forces.size() == 1 ? "" : "s") +
               " on fresh seeds where the expected variance of ln f_50 is least";
  return out;
}

}  // namespace jamflow::search
