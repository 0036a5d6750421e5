// Step logic of the adaptive f_c search: bracket from the continuum estimate, bisect in log f.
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

struct FcSearchOptions {
  double rel_tol = 0.05;          // stop when (f_high - f_low)/f_c < rel_tol
  double bracket_factor = 2.0;    // first bracket [f_est/factor, f_est*factor]; expansion step
  double f_min = 1e-9;            // the search never goes outside [f_min, f_max]
  double f_max = 10.0;
  int max_jobs = 40;              // per (phi0, H), the f = 0 pressure job not counted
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
  // Bisecting (state run on a bracket): whatever sides next_f's runs answer, the bracket then
  // meets rel_tol, so f_high is one of these forces or, when all answer "below", the old f_high.
  // The server runs them with the classify rule's stop_on "below": an "above" there goes on to
  // the full steady rule at once, where confirm_f_c would otherwise run that force a second time
  // (with P > 1 forces every "above" among them runs to the steady rule, not only the lowest).
  bool final_round = false;
};
// `forces`: how many forces this round may submit (the free workers given to this series).
// With forces = P > 1 a bracket is cut by P-section in log f (P forces equally spaced in
// ln f inside it, never more than the bracket needs to meet rel_tol), an expansion tries
// P steps of the factor at once, and the first bracket gets P forces from f_est/factor to
// f_est*factor (at least its two ends).
// `onset`: an onset fit of the series (extrapolate_onset) or null. When it is ok and its 95 % interval
// cuts the bracket to a narrower one, the round's forces go inside that cut instead: with one
// force its centre in log f; with P >= 2 its ends that lie strictly inside the bracket, and the
// rest equally spaced in log f between them. The bracket is still decided by runs alone: a
// wrong interval costs a round, never a wrong f_c.
FcSearchStep fc_search_step(const FcSearchOptions& options, double H, double f_estimate,
                            const std::vector<FluxPoint>& points, int forces = 1,
                            const OnsetExtrapolation* onset = nullptr);

// Points a uniform grid in log f would need to reach the same resolution over the first
// bracket: ceil(ln(factor^2)/ln(1 + rel_tol)) + 1.
std::int64_t uniform_grid_jobs(const FcSearchOptions& options);

}  // namespace jamflow::analysis
