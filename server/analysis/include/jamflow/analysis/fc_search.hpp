// Step logic of the adaptive f_c search: bracket from the continuum estimate, then narrow it on
// the bisection's lattice in log f (regula falsi on sqrt(Q), or plain bisection).
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/onset_extrapolation.hpp"
#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

// ---- the adaptive f_c search ----

// f_c = 2 mu_s Pi/(rho_s phi0 H) (Eq. Eq:fc).
double continuum_fc(double mu_s, double Pi, double phi0, double H);

// Where a one-force round places its force inside a bracket [f_low, f_high].
enum class FcPlacement {
  // The midpoint in log f.
  bisect,
  // Interpolation on the bisection's lattice. The paper's onset law Q = alpha (beta xi - 1)^2
  // (Eq:scaling) makes sqrt(Q) linear in f above the onset, so the force goes where
  // sqrt(Q) - sqrt(Q_th) is estimated to cross zero: on the secant through the two smallest
  // forces above Q_th when that lands inside the bracket, else by regula falsi between the
  // bracket's ends with the Illinois rule (Dowell & Jarratt, BIT 11, 168 (1971)), which halves
  // the weight of an end that survived the last two rounds so the search does not creep
  // towards it one cell at a time. The estimate is rounded to the nearest of the forces a
  // bisection of the first bracket could reach (its dyadic tree down to the cells that meet
  // rel_tol, each point computed as bisection computes it, to the last bit), strictly inside
  // the bracket. Every force is one bisection could try (the same trajectory; the stop rule can differ
  // when only one of the two reaches it in its closing round, final_round), and the
  // bracket is decided by runs alone: a poor guess costs rounds, never a wrong f_c; where runs'
  // sides are not monotone in f (near f_c at small H) other forces can end on another crossing.
  interpolate,
};
const char* fc_placement_name(FcPlacement placement);

struct FcSearchOptions {
  double rel_tol = 0.05;        // stop when (f_high - f_low)/f_c < rel_tol
  double bracket_factor = 2.0;  // first bracket [f_est/factor, f_est*factor]; expansion step
  double f_min = 1e-9;          // the search never goes outside [f_min, f_max]
  double f_max = 10.0;
  int max_jobs = 40;  // per (phi0, H), the f = 0 pressure job not counted
  // One-force rounds on a bracket. Bisection by default: interpolation saves runs but, where
  // the runs' sides are not monotone in f near f_c (measured at H = 50 and 100,
  // docs/records/time-to-answer-notebook/notebook.md), ends on another crossing than the bisection of the same runs.
  FcPlacement placement = FcPlacement::bisect;
};
// Throws std::invalid_argument naming the field when an option is out of range.
void validate(const FcSearchOptions& options);

// What to do next for one (phi0, H), given the flux points measured so far (finished jobs
// only; the caller waits while any job of the series is still pending).
// state: "run" (submit next_f), "converged" (f_c, f_low, f_high final), "failed" (reason says
// why: the bracket left [f_min, f_max] or max_jobs was reached).
struct FcSearchStep {
  std::string state;
  std::vector<double> next_f;
  std::optional<double> f_low;   // largest jammed force below f_high
  std::optional<double> f_high;  // smallest flowing force (f_c by the paper's rule)
  std::optional<double> f_c;
  std::string reason;
  bool onset_placed = false;  // next_f lies in the onset fit's interval (see below)
  bool interpolated = false;  // next_f placed by regula falsi (FcPlacement::interpolate)
  // Narrowing a bracket (state run): an "above" answer of any of next_f's runs closes the
  // bracket, i.e. each force and the next lower of {f_low, next_f} meet rel_tol (the force that
  // answers "above" lowest becomes f_high, its lower neighbour f_low). In a bisection that is
  // the last round, where whatever the runs answer the bracket then meets rel_tol. The server
  // runs these forces with the classify rule's stop_on "below": an "above" there goes on to the
  // full steady rule at once, where confirm_f_c would otherwise run that force a second time
  // (with P > 1 forces every "above" among them runs to the steady rule, not only the lowest).
  bool final_round = false;
};
// `points`: the series' answered forces in the order their jobs were submitted (the Illinois
// rule reads which bracket end the latest rounds moved).
// `forces`: how many forces this round may submit (the free workers given to this series).
// With forces = P > 1 a bracket is cut by P-section in log f (P forces equally spaced in
// ln f inside it, never more than the bracket needs to meet rel_tol), an expansion tries
// P steps of the factor at once, and the first bracket gets P forces from f_est/factor to
// f_est*factor (at least its two ends).
// `onset`: an onset fit of the series (extrapolate_onset) or null. When it is ok and its 95 % interval
// cuts the bracket to a narrower one, the round's forces go inside that cut instead: with one
// force its centre in log f; with P >= 2 its ends that lie strictly inside the bracket, and the
// rest equally spaced in log f between them. The bracket is still decided by runs alone: a
// wrong interval costs a round, never a wrong f_c. With one force and no onset placement,
// options.placement decides (a bracket off the lattice, e.g. from P-section rounds, is bisected).
FcSearchStep fc_search_step(const FcSearchOptions& options, double H, double f_estimate,
                            const std::vector<FluxPoint>& points, int forces = 1,
                            const OnsetExtrapolation* onset = nullptr);

// Points a uniform grid in log f would need to reach the same resolution over the first
// bracket: ceil(ln(factor^2)/ln(1 + rel_tol)) + 1.
std::int64_t uniform_grid_jobs(const FcSearchOptions& options);

}  // namespace jamflow::analysis
