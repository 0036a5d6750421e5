// Step logic of the adaptive f_c search: bracket from the continuum estimate, then bisect in log f.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "jamflow/analysis/fc_search.hpp"

namespace jamflow::analysis {

double continuum_fc(double mu_s, double Pi, double phi0, double H) {
  if (!(phi0 > 0.0) || !(H > 0.0)) throw std::invalid_argument("phi0 and H must be > 0");
  return 2.0 * mu_s * Pi / (k_rho_s * phi0 * H);
}

void validate(const FcSearchOptions& o) {
  auto refuse = [](const std::string& message) { throw std::invalid_argument(message); };
  if (!(o.rel_tol >= 1e-4 && o.rel_tol <= 1.0)) refuse("fc_search.rel_tol must be in [0.0001, 1], got " + std::to_string(o.rel_tol));
  if (!(o.bracket_factor > 1.0 && o.bracket_factor <= 100.0)) {
    refuse("fc_search.bracket_factor must be in (1, 100], got " + std::to_string(o.bracket_factor));
  }
  if (!(o.f_min > 0.0)) refuse("fc_search.f_min must be > 0, got " + std::to_string(o.f_min));
  if (!(o.f_max > o.f_min && o.f_max <= 10.0)) refuse("fc_search.f_max must be in (f_min, 10], got " + std::to_string(o.f_max));
  if (!(o.max_jobs >= 2 && o.max_jobs <= 1000)) refuse("fc_search.max_jobs must be in [2, 1000], got " + std::to_string(o.max_jobs));
}

namespace {

// The forces of one round inside the onset interval cut to the open bracket (lo, hi); empty
// when the interval does not narrow the bracket.
std::vector<double> forces_in_onset_interval(const OnsetExtrapolation& onset, double lo, double hi, int forces) {
  const double a = std::max(lo, onset.f_low), b = std::min(hi, onset.f_high);
  if (!(a < b) || (a == lo && b == hi)) return {};
  std::vector<double> out;
  if (forces == 1) {
    out.push_back(std::sqrt(a * b));
    return out;
  }
  // Ends strictly inside the bracket are unknown sides and are tried; the bracket's own ends are known.
  const bool try_a = a > lo, try_b = b < hi;
  const int ends = (try_a ? 1 : 0) + (try_b ? 1 : 0);
  const int interior = forces - ends;
  if (try_a) out.push_back(a);
  for (int k = 1; k <= interior; ++k) {
    out.push_back(a * std::pow(b / a, static_cast<double>(k) / static_cast<double>(interior + 1)));
  }
  if (try_b) out.push_back(b);
  return out;
}

}  // namespace

FcSearchStep fc_search_step(const FcSearchOptions& options, double H, double f_estimate,
                            const std::vector<FluxPoint>& points, int forces, const OnsetExtrapolation* onset) {
  validate(options);
  if (forces < 1 || forces > 64) throw std::invalid_argument("forces per round must be in [1, 64], got " + std::to_string(forces));
  std::vector<FluxPoint> forced;
  for (const auto& p : points) {
    if (p.f > 0.0) forced.push_back(p);
  }
  FcSearchStep step;
  const Crossing crossing = critical_force(H, forced);
  step.f_low = crossing.below;
  step.f_high = crossing.above;
  auto clamp = [&](double f) { return std::clamp(f, options.f_min, options.f_max); };
  auto fail = [&](std::string reason) {
    step.state = "failed";
    step.next_f.clear();
    step.reason = std::move(reason);
    return step;
  };

  if (crossing.state == "bracketed") {
    const double lo = *crossing.below, hi = *crossing.above;
    step.f_c = hi;
    if ((hi - lo) / hi < options.rel_tol) {
      step.state = "converged";
      step.reason = "(f_high - f_low)/f_c = " + std::to_string((hi - lo) / hi) + " < rel_tol";
      return step;
    }
    // P-section in log f: P interior forces cut ln(hi/lo) into P + 1 equal parts; no more
    // than the parts needed for (f_high - f_low)/f_c < rel_tol, i.e. ln(hi/lo)/(P + 1) below
    // -ln(1 - rel_tol).
    const double needed_parts = std::ceil(std::log(hi / lo) / -std::log1p(-options.rel_tol));
    const int p = std::clamp(static_cast<int>(needed_parts) - 1, 1, forces);
    if (onset && onset->ok) step.next_f = forces_in_onset_interval(*onset, lo, hi, p);
    step.onset_placed = !step.next_f.empty();
    for (int k = 1; k <= p && !step.onset_placed; ++k) {
      step.next_f.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(p + 1)));
    }
    // Final when every bracket these forces can leave, a neighbouring pair of {lo, next_f, hi},
    // meets the convergence test above.
    std::vector<double> ends = step.next_f;
    ends.push_back(lo);
    ends.push_back(hi);
    std::sort(ends.begin(), ends.end());
    step.final_round = true;
    for (std::size_t k = 0; k + 1 < ends.size(); ++k) {
      if (!((ends[k + 1] - ends[k]) / ends[k + 1] < options.rel_tol)) step.final_round = false;
    }
  } else if (crossing.state == "empty") {
    if (!(f_estimate > 0.0) || !std::isfinite(f_estimate)) return fail("no positive continuum estimate of f_c");
    const double lo = clamp(f_estimate / options.bracket_factor), hi = clamp(f_estimate * options.bracket_factor);
    const int p = std::max(2, forces);
    if (!(lo < hi)) {
      step.next_f = {lo};
    } else {
      for (int k = 0; k < p; ++k) {
        step.next_f.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(p - 1)));
      }
    }
  } else if (crossing.state == "all_below") {
    const double top = *crossing.below;  // the largest force tried, still jammed
    if (top >= options.f_max) return fail("still jammed at f_max = " + std::to_string(options.f_max));
    for (int k = 1; k <= forces; ++k) {
      const double f = clamp(top * std::pow(options.bracket_factor, k));
      if (step.next_f.empty() || f > step.next_f.back()) step.next_f.push_back(f);
    }
  } else {  // all_above
    const double bottom = *crossing.above;  // the smallest force tried, already flowing
    step.f_c = bottom;
    if (bottom <= options.f_min) return fail("still flowing at f_min = " + std::to_string(options.f_min));
    for (int k = 1; k <= forces; ++k) {
      const double f = clamp(bottom / std::pow(options.bracket_factor, k));
      if (step.next_f.empty() || f < step.next_f.back()) step.next_f.push_back(f);
    }
  }
  if (static_cast<int>(forced.size() + step.next_f.size()) > options.max_jobs) {
    return fail("max_jobs = " + std::to_string(options.max_jobs) + " reached before the bracket met rel_tol");
  }
  step.state = "run";
  return step;
}

std::int64_t uniform_grid_jobs(const FcSearchOptions& options) {
  validate(options);
  const double span = 2.0 * std::log(options.bracket_factor);
  return static_cast<std::int64_t>(std::ceil(span / std::log1p(options.rel_tol))) + 1;
}

}  // namespace jamflow::analysis
