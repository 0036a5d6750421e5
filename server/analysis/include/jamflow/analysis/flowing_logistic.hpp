// f_50, the force at which half the runs flow, with its 95 % interval: a logistic fit to the
// sides of Q_th that a search's runs answered.
//
// Near f_c one run per force is one sample of a chaotic trajectory (docs/records/time-to-answer-notebook/notebook.md,
// "coin flips at f_c"): the bracket of a search is one sample of a band of forces over which the
// side is random. Over every answered run of a series (the bisection's, the onset probes', the
// replicas of the ends) this fits
//
//   P(flow | f) = 1 / (1 + exp(-(ln f - ln f_50) / w))
//
// by maximum likelihood over (ln f_50, w), and gives f_50's 95 % interval where the profile
// log-likelihood max_w log L(ln f_50, w) is within chi^2_1(0.95)/2 = 1.92 of its maximum
// (profile likelihood: D. J. Venzon and S. H. Moolgavkar, Appl. Stat. 37, 87 (1988)). When every
// run below is at a lower f than every run that flows (separable runs: a bisection without
// replicas) the fit's width w runs to its floor, f_50 lies in the bracket, and the interval
// reaches about half way to the nearest runs outside it; replicas make w, and the interval, a
// measure of the coin flips. With a search's few runs the interval is too narrow when the band
// is wide: build/bench/flowing_fit_coverage measures how often it holds the true f_50 on
// simulated searches (docs/api.md).
#pragma once

#include <string>
#include <vector>

namespace jamflow::analysis {

// One answered run: its force and its side of Q_th as the f_c rule counts it.
struct SideSample {
  double f = 0.0;
  bool flows = false;
};

struct FlowingLogisticFit {
  bool ok = false;
  std::string reason;  // why there is no fit (ok false), or what limits one (not bounded); else ""
  int runs = 0;
  int flowing = 0;
  double f_50 = 0.0;
  double f_low = 0.0, f_high = 0.0;  // f_50's 95 % profile-likelihood interval
  // w, the width of the transition in ln f (P goes from 27 % to 73 % over ln f_50 -+ w).
  double width = 0.0;
  // False when the interval reaches the end of the range searched (0.3 in ln f beyond the
  // outermost runs): the data do not bound f_50 on that side.
  bool bounded = true;
};

// Range of w searched, in ln f: the floor stands for "sharper than the runs can tell"; for
// separable runs whose gap (the lowest flowing run's ln f less the highest run below's) is under
// 1e-2, the floor is a tenth of the gap, so that f_50 stays inside it.
inline constexpr double k_logistic_width_min = 1e-3;
inline constexpr double k_logistic_width_max = 1.0;

// No fit (ok false, reason says why) without runs or when every run answers the same side.
// Throws std::invalid_argument for a force that is not finite and positive.
FlowingLogisticFit fit_flowing_logistic(const std::vector<SideSample>& samples);

}  // namespace jamflow::analysis
