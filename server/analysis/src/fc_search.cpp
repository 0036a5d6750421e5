// Step logic of the adaptive f_c search: bracket from the continuum estimate, then narrow it on
// the bisection's lattice (regula falsi on sqrt(Q), or bisection in log f).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include "jamflow/analysis/fc_search.hpp"

namespace jamflow::analysis {

const char* fc_placement_name(FcPlacement placement) {
  switch (placement) {
    case FcPlacement::bisect: return "bisect";
    case FcPlacement::interpolate: return "interpolate";
  }
  return "unknown";
}

double continuum_fc(double mu_s, double Pi, double phi0, double H) {
  if (!(phi0 > 0.0) || !(H > 0.0)) throw std::invalid_argument("phi0 and H must be > 0");
  return 2.0 * mu_s * Pi / (k_rho_s * phi0 * H);
}

void validate(const FcSearchOptions& o) {
  auto refuse = [](const std::string& message) { throw std::invalid_argument(message); };
  if (!(o.rel_tol >= 1e-4 && o.rel_tol <= 1.0))
    refuse("fc_search.rel_tol must be in [0.0001, 1], got " + std::to_string(o.rel_tol));
  if (!(o.bracket_factor > 1.0 && o.bracket_factor <= 100.0)) {
    refuse("fc_search.bracket_factor must be in (1, 100], got " + std::to_string(o.bracket_factor));
  }
  if (!(o.f_min > 0.0)) refuse("fc_search.f_min must be > 0, got " + std::to_string(o.f_min));
  if (!(o.f_max > o.f_min && o.f_max <= 10.0))
    refuse("fc_search.f_max must be in (f_min, 10], got " + std::to_string(o.f_max));
  if (!(o.max_jobs >= 2 && o.max_jobs <= 1000))
    refuse("fc_search.max_jobs must be in [2, 1000], got " + std::to_string(o.max_jobs));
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

// The bisection's lattice: the dyadic tree of the first bracket [A, B] (the first pair of forces
// that bracketed f_c), depth levels deep, where depth is the first whose cells meet the
// convergence test. Point k of 2^depth has the value bisection computes for it, lo *
// pow(hi / lo, 0.5) of its parent cell's ends, to the last bit: the same force is the same job
// and the same run (near f_c a run's side can change with the last bit of f; the dynamics are
// chaotic).
struct BisectionLattice {
  double A = 0.0, B = 0.0;
  int depth = 0;
  std::int64_t cells() const { return std::int64_t{1} << depth; }
  // The index of f on the lattice, or nullopt when f is not (to 1e-6 of a cell) a lattice point.
  std::optional<std::int64_t> index(double f) const {
    const double exact = std::log(f / A) / std::log(B / A) * static_cast<double>(cells());
    const double k = std::round(exact);
    if (!(std::abs(exact - k) < 1e-6) || k < 0.0 || k > static_cast<double>(cells())) return std::nullopt;
    return static_cast<std::int64_t>(k);
  }
  double value(std::int64_t k) const {
    double lo = A, hi = B;
    std::int64_t k_lo = 0, k_hi = cells();
    while (true) {
      if (k == k_lo) return lo;
      if (k == k_hi) return hi;
      const std::int64_t k_mid = (k_lo + k_hi) / 2;
      const double mid = lo * std::pow(hi / lo, 0.5);
      if (k == k_mid) return mid;
      if (k < k_mid) {
        hi = mid;
        k_hi = k_mid;
      } else {
        lo = mid;
        k_lo = k_mid;
      }
    }
  }
};

std::optional<BisectionLattice> bisection_lattice(const FcSearchOptions& options, double A, double B) {
  BisectionLattice lattice{A, B, 0};
  while (!(1.0 - std::pow(A / B, 1.0 / static_cast<double>(lattice.cells())) < options.rel_tol)) {
    if (++lattice.depth > 40) return std::nullopt;
  }
  return lattice;
}

// One force inside the bracket (lo, hi) of `forced` (answered forces in the order their jobs
// were submitted), a point of the bisection's lattice strictly inside the bracket, where
// g(f) = sqrt(max(Q, 0)) - sqrt(Q_th) is estimated to cross zero:
//   1. the onset line: the secant of g through the two smallest forces above Q_th (the bracket's
//      f_high and the next), extrapolated down; used when its zero rounds to a point strictly
//      inside the bracket. Exact for the onset law; below the onset sqrt(Q) is not on that line.
//   2. otherwise regula falsi between the bracket's ends, with the Illinois rule: an end that
//      survived the last s >= 2 rounds (the other end moved s times in a row) counts with
//      weight 2^-(s-1).
// Empty (the caller bisects) when the bracket's ends are not lattice points or are neighbours,
// or g does not change sign across the bracket.
std::optional<double> interpolated_force(const FcSearchOptions& options, double H, const std::vector<FluxPoint>& forced,
                                         double lo, double hi) {
  // Replay the bracket round by round: its first pair (the lattice's root), and which end the
  // last rounds moved.
  std::vector<FluxPoint> so_far;
  std::optional<double> root_low, root_high, last_below, last_above;
  int streak = 0;
  bool streak_moves_below = false;
  for (const auto& p : forced) {
    so_far.push_back(p);
    const Crossing c = critical_force(H, so_far);
    if (c.state != "bracketed") continue;
    if (!root_low) {
      root_low = c.below;
      root_high = c.above;
    }
    const bool below_moved = last_below && c.below != last_below;
    const bool above_moved = last_above && c.above != last_above;
    if (below_moved != above_moved) {
      streak = (streak > 0 && streak_moves_below == below_moved) ? streak + 1 : 1;
      streak_moves_below = below_moved;
    } else if (below_moved && above_moved) {
      streak = 0;
    }
    last_below = c.below;
    last_above = c.above;
  }
  if (!root_low || !(*root_low < *root_high)) return std::nullopt;
  const auto lattice = bisection_lattice(options, *root_low, *root_high);
  if (!lattice) return std::nullopt;
  const auto k_lo = lattice->index(lo), k_hi = lattice->index(hi);
  if (!k_lo || !k_hi || *k_hi - *k_lo < 2) return std::nullopt;

  const double root_threshold = std::sqrt(flux_threshold(H));
  auto g = [&](const FluxPoint& p) { return std::sqrt(std::max(p.Q, 0.0)) - root_threshold; };
  double g_lo = 0.0, g_hi = 0.0;
  std::vector<FluxPoint> above;  // f >= hi with Q > Q_th
  for (const auto& p : forced) {
    if (p.f == lo) g_lo = g(p);
    if (p.f == hi) g_hi = g(p);
    if (p.f >= hi && g(p) > 0.0) above.push_back(p);
  }
  if (!(g_lo <= 0.0 && g_hi > 0.0)) return std::nullopt;
  // The nearest lattice index to f (in ln f), as a real number; inside (k_lo, k_hi) or not.
  auto index_of = [&](double f) {
    return std::round(std::log(f / lattice->A) / std::log(lattice->B / lattice->A) *
                      static_cast<double>(lattice->cells()));
  };
  const double first = static_cast<double>(*k_lo + 1), last = static_cast<double>(*k_hi - 1);
  std::sort(above.begin(), above.end(), [](const FluxPoint& a, const FluxPoint& b) { return a.f < b.f; });
  if (above.size() >= 2 && above[1].f > above[0].f && g(above[1]) > g(above[0])) {
    const double f_line = above[0].f - g(above[0]) * (above[1].f - above[0].f) / (g(above[1]) - g(above[0]));
    if (f_line > lo && f_line < hi) {
      const double k = index_of(f_line);
      if (k >= first && k <= last) return lattice->value(static_cast<std::int64_t>(k));
    }
  }
  if (streak >= 2) (streak_moves_below ? g_hi : g_lo) *= std::pow(0.5, streak - 1);
  const double f_zero = lo + (hi - lo) * (-g_lo) / (g_hi - g_lo);
  return lattice->value(static_cast<std::int64_t>(std::clamp(index_of(f_zero), first, last)));
}

}  // namespace

FcSearchStep fc_search_step(const FcSearchOptions& options, double H, double f_estimate,
                            const std::vector<FluxPoint>& points, int forces, const OnsetExtrapolation* onset) {
  validate(options);
  if (forces < 1 || forces > 64)
    throw std::invalid_argument("forces per round must be in [1, 64], got " + std::to_string(forces));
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
    if (!step.onset_placed && p == 1 && options.placement == FcPlacement::interpolate) {
      if (const auto f = interpolated_force(options, H, forced, lo, hi)) {
        step.next_f.push_back(*f);
        step.interpolated = true;
      }
    }
    if (step.next_f.empty()) {
      for (int k = 1; k <= p; ++k) {
        step.next_f.push_back(lo * std::pow(hi / lo, static_cast<double>(k) / static_cast<double>(p + 1)));
      }
    }
    // An "above" answer closes the bracket when every force and its lower neighbour among
    // {lo, next_f} meet the convergence test above.
    std::vector<double> ends = step.next_f;
    ends.push_back(lo);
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
  } else {                                  // all_above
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
