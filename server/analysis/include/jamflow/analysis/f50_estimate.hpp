// f_c as a measurement: f_50, the force at which half of independent samples flow in their
// steady state, with a 95 % credible interval from the sides of Q_th that the runs answered.
//
// Near f_c a finite system's side is random: one seed at one force is one draw (docs/analysis.md,
// "f_c as a measurement"). The model is the psychometric one (Watson & Pelli, QUEST, Percept.
// Psychophys. 33, 113 (1983); Kontsevich & Tyler, Psi, Vision Res. 39, 2729 (1999)):
//
//   P(flow | f) = 1 / (1 + exp(-(ln f - ln f_50) / w)),
//
// each independent sample (a fresh seed: its own placement, preparation and trajectory) a
// Bernoulli draw. The posterior of (ln f_50, w) is computed on a grid under a flat prior on
// ln f_50 over F50Prior's range and p(w) ~ w^(-1/2) on [0.04, 0.5]; f_c is the posterior median of f_50,
// the interval its 2.5 % and 97.5 % quantiles with w marginalised out (not profiled: with a
// search's few runs a profile interval is too narrow when the band is wide, as the removed
// bisection's flowing_fit showed on simulated searches, docs/records/time-to-answer-notebook/notebook.md). Runs that
// share a seed share its packing and are not independent: each run of a seed with n runs enters the likelihood with
// weight 1/n, so a seed counts as one sample at most (conservative: the interval is wider than the data may allow).
// Units: d0 = m0 = k = 1.
//
// A run that flowed steadily near the threshold can also carry its steady Q. Where the flow is
// continuous through Q_th (steady flow below Q_th as well as above, as at H = 100), the model is
// a censored (Tobit) regression with the same logistic band (docs/analysis.md):
//
//   ln(Q / Q_th) = b (ln f - ln f_50) + b w eps,   eps logistic,
//
// so that P(Q > Q_th | f) is the band above. b = d ln Q / d ln f is a nuisance parameter,
// marginalised under p(b) ~ 1/b on [0.3, 30]. A run whose steady Q lies in [0.3, 3] Q_th
// enters with its density, p(Q) = logistic_pdf(eps) / (b w); every other run with its side.
// Where the sides arrest below Q_th (H = 50), the flowing branch starts at about 2.6 Q_th and
// is flat in f: the model is wrong there (docs/records/f50-steady-q-2026-12-25), so a series'
// Q values enter only once one of its runs flowed steadily below Q_th in the window.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace jamflow::analysis {

// One answered run: its force, its seed and its side of Q_th as the f_c rule counts it.
struct SampleRun {
  SampleRun() = default;
  // {f, seed, flows} as before the steady Q; a fourth value gives it.
  SampleRun(double f_, std::uint64_t seed_, bool flows_, std::optional<double> Q_ = std::nullopt)
      : f(f_), seed(seed_), flows(flows_), Q(Q_) {}
  double f = 0.0;
  std::uint64_t seed = 0;
  bool flows = false;
  // The steady Q in units of Q_th (Q / Q_th), for a run that reached the steady rule (not a
  // classified, arrested or capped run); none when the run gives only its side. It must agree
  // with the side: flows exactly when Q > 1.
  std::optional<double> Q;
};
// The steady Q that enters with its density: [low, high] in units of Q_th.
inline constexpr double k_steady_Q_low = 0.3, k_steady_Q_high = 3.0;

// The continuum estimate f_c = 2 mu_s Pi/(rho_s phi0 H) (Eq. Eq:fc, rho_s = 4/pi): the centre
// of a search's prior (prior_around). Throws std::invalid_argument unless phi0 > 0 and H > 0.
double continuum_fc(double mu_s, double Pi, double phi0, double H);

struct F50Prior {
  double ln_f_low = 0.0, ln_f_high = 0.0;  // flat prior on ln f_50 over [low, high]
  // p(w) ~ w^(-1/2) (uniform in sqrt w) on [w_low, w_high]. The floor is the narrowest band
  // recorded on real scenes (w = 0.04-0.22): below it a search's few runs that happen to look
  // separable would stop it early with too small an interval, as the first ci 0.1 search at
  // (0.85, 50, 50) did with w = 0.023 (docs/records/f50-early-stop-2026-12-25).
  double w_low = 0.04, w_high = 0.5;
};
// The range a search assumes around a continuum estimate f_est (Eq:fc): f_est/30 to 30 f_est,
// clipped to [f_min, f_max]. With mu_s = 0.1 the estimate was 0.8-1.55 times the measured f_c
// on the nine recorded series (docs/records/time-to-answer-notebook/notebook.md): the range leaves room for a poor
// mu_s.
F50Prior prior_around(double f_estimate, double f_min, double f_max);
// For runs without an estimate (a grid sweep): a factor 3 beyond the forces run.
F50Prior prior_of_runs(const std::vector<SampleRun>& runs);

struct F50Estimate {
  bool ok = false;
  std::string reason;  // why there is no estimate (ok false), or what limits it (not bounded)
  int runs = 0, seeds = 0, flowing = 0;
  double f_c = 0.0;                    // posterior median of f_50
  double ci_low = 0.0, ci_high = 0.0;  // its 95 % equal-tailed credible interval
  double w = 0.0;                      // posterior median of w (P goes 27 % to 73 % over ln f_50 -+ w)
  // (ci_high - ci_low) / (2 f_c): what fc_search.ci is compared with.
  double half_width = 0.0;
  // False when the interval reaches an end of the prior's range: the runs do not bound f_c there.
  bool bounded = true;
  // Runs whose steady Q entered the likelihood (0: sides only), and the posterior median of
  // b = d ln Q / d ln f when they did (0 otherwise).
  int steady_Q_runs = 0;
  double Q_slope = 0.0;
};

// The posterior on a grid: a coarse pass over the prior's range, then a fine one over the
// region that holds its mass. Throws std::invalid_argument for a force that is not finite and
// positive, a Q that is not finite and positive or disagrees with its run's side, or a prior
// range that is empty.
class F50Posterior {
 public:
  F50Posterior(const std::vector<SampleRun>& runs, const F50Prior& prior);
  // No estimate (ok false) without runs; with runs the interval says what they bound.
  F50Estimate estimate() const;
  // The posterior's quantile p of ln f_50.
  double ln_f50_quantile(double p) const;
  double w_median() const;
  // The expected variance of ln f_50 once runs at each of `ln_f` (fresh seeds) have answered,
  // averaged over the outcomes the posterior predicts (2^n of them; n at most 6).
  double expected_variance(std::span<const double> ln_f) const;
  // For each of `candidates`: the expected variance of ln f_50 once runs at `beside` (at most 5)
  // and at that candidate have answered. One pass over the grid for every candidate.
  std::vector<double> expected_variances(std::span<const double> beside, std::span<const double> candidates) const;
  const F50Prior& prior() const { return m_prior; }

 private:
  void fill(const std::vector<SampleRun>& runs, double mu_low, double mu_high, bool with_steady_Q);
  std::vector<double> mu_marginal() const;
  F50Prior m_prior;
  int m_runs = 0, m_seeds = 0, m_flowing = 0, m_steady_Q_runs = 0;
  double m_Q_slope = 0.0;
  std::vector<double> m_mu, m_w;
  std::vector<double> m_weight;  // normalised, m_mu.size() x m_w.size(), w fastest
};

// Convenience: F50Posterior(runs, prior).estimate().
F50Estimate estimate_f50(const std::vector<SampleRun>& runs, const F50Prior& prior);

}  // namespace jamflow::analysis
