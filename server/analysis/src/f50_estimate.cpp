// f_50 and its 95 % credible interval: the grid posterior of a logistic band in ln f.
#include "jamflow/analysis/f50_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

namespace {

constexpr int k_mu_points = 121;
constexpr int k_w_points = 20;
// The grid of b = d ln Q / d ln f for the steady Q (log-spaced, prior p(b) ~ 1/b): the recorded
// slopes at H = 100 are 2.7 and 6.2 (docs/records/f50-steady-q-2026-12-25).
constexpr int k_slope_points = 21;
constexpr double k_slope_low = 0.3, k_slope_high = 30.0;
// A coarse cell whose marginal is below this fraction of the largest one holds no mass for the
// fine pass.
constexpr double k_mass_floor = 1e-10;

// log(1 / (1 + exp(-z))), stable for any z.
double log_sigmoid(double z) { return z >= 0.0 ? -std::log1p(std::exp(-z)) : z - std::log1p(std::exp(z)); }
double sigmoid(double z) { return z >= 0.0 ? 1.0 / (1.0 + std::exp(-z)) : std::exp(z) / (1.0 + std::exp(z)); }
// log of the logistic density e^-z / (1 + e^-z)^2, stable for any z.
double log_logistic_density(double z) {
  const double a = std::abs(z);
  return -a - 2.0 * std::log1p(std::exp(-a));
}

bool in_steady_window(const SampleRun& r) { return r.Q && *r.Q >= k_steady_Q_low && *r.Q <= k_steady_Q_high; }

std::vector<double> linspace(double low, double high, int n) {
  std::vector<double> out(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) out[static_cast<std::size_t>(k)] = low + (high - low) * k / (n - 1);
  return out;
}

std::vector<double> log_spaced(double low, double high, int n) {
  auto out = linspace(std::log(low), std::log(high), n);
  for (auto& v : out) v = std::exp(v);
  return out;
}

}  // namespace

double continuum_fc(double mu_s, double Pi, double phi0, double H) {
  if (!(phi0 > 0.0) || !(H > 0.0)) throw std::invalid_argument("phi0 and H must be > 0");
  return 2.0 * mu_s * Pi / (k_rho_s * phi0 * H);
}

F50Prior prior_around(double f_estimate, double f_min, double f_max) {
  if (!(f_estimate > 0.0) || !std::isfinite(f_estimate)) {
    throw std::invalid_argument("f_estimate must be finite and positive");
  }
  F50Prior prior;
  prior.ln_f_low = std::max(std::log(f_estimate / 30.0), std::log(f_min));
  prior.ln_f_high = std::min(std::log(f_estimate * 30.0), std::log(f_max));
  return prior;
}

F50Prior prior_of_runs(const std::vector<SampleRun>& runs) {
  F50Prior prior;
  if (runs.empty()) throw std::invalid_argument("prior_of_runs needs at least one run");
  double low = runs.front().f, high = runs.front().f;
  for (const auto& r : runs) {
    low = std::min(low, r.f);
    high = std::max(high, r.f);
  }
  prior.ln_f_low = std::log(low / 3.0);
  prior.ln_f_high = std::log(high * 3.0);
  return prior;
}

F50Posterior::F50Posterior(const std::vector<SampleRun>& runs, const F50Prior& prior) : m_prior(prior) {
  if (!(prior.ln_f_high > prior.ln_f_low) || !(prior.w_high > prior.w_low) || !(prior.w_low > 0.0)) {
    throw std::invalid_argument("the f_50 prior's range is empty");
  }
  std::map<std::uint64_t, int> per_seed;
  for (const auto& r : runs) {
    if (!(r.f > 0.0) || !std::isfinite(r.f)) throw std::invalid_argument("a run's f must be finite and positive");
    if (r.Q && (!(*r.Q > 0.0) || !std::isfinite(*r.Q))) {
      throw std::invalid_argument("a run's steady Q / Q_th must be finite and positive");
    }
    if (r.Q && (*r.Q > 1.0) != r.flows) {
      throw std::invalid_argument("a run's steady Q / Q_th and its side disagree: flows must be Q / Q_th > 1");
    }
    ++per_seed[r.seed];
    if (r.flows) ++m_flowing;
  }
  m_runs = static_cast<int>(runs.size());
  m_seeds = static_cast<int>(per_seed.size());
  // The coarse pass reads the sides only: it finds where the mass lies, and the steady Q (whose
  // runs' sides it includes) sharpens the posterior within that region.
  fill(runs, prior.ln_f_low, prior.ln_f_high, false);
  if (runs.empty()) return;
  // The fine pass: the coarse cells that hold mass, one cell of margin each side.
  const auto marginal = mu_marginal();
  const double top = *std::max_element(marginal.begin(), marginal.end());
  std::size_t first = 0, last = marginal.size() - 1;
  while (first < last && marginal[first] < k_mass_floor * top) ++first;
  while (last > first && marginal[last] < k_mass_floor * top) --last;
  const double low = m_mu[first == 0 ? 0 : first - 1];
  const double high = m_mu[std::min(last + 1, m_mu.size() - 1)];
  fill(runs, low, high, true);
}

void F50Posterior::fill(const std::vector<SampleRun>& runs, double mu_low, double mu_high, bool with_steady_Q) {
  m_mu = linspace(mu_low, mu_high, k_mu_points);
  m_w = log_spaced(m_prior.w_low, m_prior.w_high, k_w_points);
  std::map<std::uint64_t, int> per_seed;
  for (const auto& r : runs) ++per_seed[r.seed];
  // The steady Q enters only where the flow is continuous through Q_th: some run flowed steadily
  // below it, in the window (at H = 50 no run does: it arrests, and the flowing branch starts
  // at about 2.6 Q_th).
  const bool continuous =
      std::any_of(runs.begin(), runs.end(), [](const SampleRun& r) { return in_steady_window(r) && !r.flows; });
  std::vector<double> ln_f, weight, side;        // runs that enter with their side
  std::vector<double> q_ln_f, q_weight, q_ln_Q;  // runs that enter with their steady Q
  for (const auto& r : runs) {
    if (with_steady_Q && continuous && in_steady_window(r)) {
      q_ln_f.push_back(std::log(r.f));
      q_weight.push_back(1.0 / per_seed[r.seed]);
      q_ln_Q.push_back(std::log(*r.Q));
    } else {
      ln_f.push_back(std::log(r.f));
      weight.push_back(1.0 / per_seed[r.seed]);
      side.push_back(r.flows ? 1.0 : -1.0);
    }
  }
  std::vector<double> q_z(q_ln_f.size());
  m_steady_Q_runs = static_cast<int>(q_ln_f.size());
  const auto slopes = q_ln_f.empty() ? std::vector<double>{} : log_spaced(k_slope_low, k_slope_high, k_slope_points);
  const std::size_t per_cell = std::max<std::size_t>(slopes.size(), 1);
  std::vector<double> log_weight(m_mu.size() * m_w.size() * per_cell);
  for (std::size_t i = 0; i < m_mu.size(); ++i) {
    for (std::size_t k = 0; k < m_w.size(); ++k) {
      double log_l = 0.0;
      for (std::size_t r = 0; r < ln_f.size(); ++r) {
        log_l += weight[r] * log_sigmoid(side[r] * (ln_f[r] - m_mu[i]) / m_w[k]);
      }
      // p(w) proportional to w^(-1/2) on [w_low, w_high] (uniform in sqrt(w)): a log-spaced point
      // carries prior mass in proportion to sqrt(w).
      log_l += 0.5 * std::log(m_w[k]);
      const std::size_t cell = (i * m_w.size() + k) * per_cell;
      if (slopes.empty()) {
        log_weight[cell] = log_l;
        continue;
      }
      // ln(Q/Q_th) = b (ln f - mu) + b w eps, z = (ln f - mu)/w. A run that reports its Q was
      // selected by it (a steady run near Q_th; the classify rule answers the others early), so
      // it enters conditioned on its Q lying in the window on its side, W+ = (0, ln 3] or
      // W- = [ln 0.3, 0]: P(side) p(Q | side, W) = p(Q) / P(W | side), with
      // p(Q) = logistic(eps) / (b w), eps = ln(Q/Q_th)/(b w) - z, and with t = z + eps,
      // P(W+ | t > 0) = sigmoid(a - z) (1 - e^-a), a = ln 3/(b w) (and W- alike, c = ln 0.3/(b w)).
      // p(b) ~ 1/b: a log-spaced point carries equal prior mass.
      for (std::size_t r = 0; r < q_ln_f.size(); ++r) q_z[r] = (q_ln_f[r] - m_mu[i]) / m_w[k];
      for (std::size_t j = 0; j < slopes.size(); ++j) {
        const double scale = slopes[j] * m_w[k];
        const double high = std::log(k_steady_Q_high) / scale, low = std::log(k_steady_Q_low) / scale;
        const double log_norm_high = std::log(scale) + std::log(-std::expm1(-high));
        const double log_norm_low = std::log(scale) + std::log(-std::expm1(low));
        double log_q = 0.0;
        for (std::size_t r = 0; r < q_ln_f.size(); ++r) {
          const double z = q_z[r];
          const double eps = q_ln_Q[r] / scale - z;
          const double term = q_ln_Q[r] > 0.0 ? log_logistic_density(eps) - log_sigmoid(high - z) - log_norm_high
                                              : log_logistic_density(eps) - log_sigmoid(z - low) - log_norm_low;
          log_q += q_weight[r] * term;
        }
        log_weight[cell + j] = log_l + log_q;
      }
    }
  }
  const double top = *std::max_element(log_weight.begin(), log_weight.end());
  double total = 0.0;
  for (auto& v : log_weight) total += (v = std::exp(v - top));
  m_weight.assign(m_mu.size() * m_w.size(), 0.0);
  std::vector<double> slope_marginal(slopes.size(), 0.0);
  for (std::size_t cell = 0; cell < m_weight.size(); ++cell) {
    for (std::size_t j = 0; j < per_cell; ++j) {
      const double v = log_weight[cell * per_cell + j] / total;
      m_weight[cell] += v;
      if (!slopes.empty()) slope_marginal[j] += v;
    }
  }
  m_Q_slope = 0.0;
  double below = 0.0;
  for (std::size_t j = 0; j < slopes.size(); ++j) {
    below += slope_marginal[j];
    if (below >= 0.5) {
      m_Q_slope = slopes[j];
      break;
    }
  }
}

std::vector<double> F50Posterior::mu_marginal() const {
  std::vector<double> out(m_mu.size(), 0.0);
  for (std::size_t i = 0; i < m_mu.size(); ++i) {
    for (std::size_t k = 0; k < m_w.size(); ++k) out[i] += m_weight[i * m_w.size() + k];
  }
  return out;
}

double F50Posterior::ln_f50_quantile(double p) const {
  // Each grid point holds its mass over the half-cells either side: the CDF is linear between
  // the midpoints (the range's ends included).
  const auto marginal = mu_marginal();
  const double step = m_mu[1] - m_mu[0];
  double below = 0.0;
  for (std::size_t i = 0; i < m_mu.size(); ++i) {
    const double cell_low = i == 0 ? m_mu[0] : m_mu[i] - step / 2;
    const double cell_high = i + 1 == m_mu.size() ? m_mu[i] : m_mu[i] + step / 2;
    if (below + marginal[i] >= p) {
      const double within = marginal[i] > 0.0 ? (p - below) / marginal[i] : 0.5;
      return cell_low + within * (cell_high - cell_low);
    }
    below += marginal[i];
  }
  return m_mu.back();
}

double F50Posterior::w_median() const {
  double below = 0.0;
  for (std::size_t k = 0; k < m_w.size(); ++k) {
    for (std::size_t i = 0; i < m_mu.size(); ++i) below += m_weight[i * m_w.size() + k];
    if (below >= 0.5) return m_w[k];
  }
  return m_w.back();
}

F50Estimate F50Posterior::estimate() const {
  F50Estimate out;
  out.runs = m_runs;
  out.seeds = m_seeds;
  out.flowing = m_flowing;
  out.steady_Q_runs = m_steady_Q_runs;
  out.Q_slope = m_Q_slope;
  if (m_runs == 0) {
    out.reason = "no answered runs";
    return out;
  }
  out.ok = true;
  const double q_low = ln_f50_quantile(0.025), q_high = ln_f50_quantile(0.975);
  out.f_c = std::exp(ln_f50_quantile(0.5));
  out.ci_low = std::exp(q_low);
  out.ci_high = std::exp(q_high);
  out.w = w_median();
  out.half_width = (out.ci_high - out.ci_low) / (2.0 * out.f_c);
  // Within a fine cell of the prior's end: the prior, not the runs, closes the interval there.
  const double step = m_mu[1] - m_mu[0];
  const bool open_low = q_low <= m_prior.ln_f_low + step;
  const bool open_high = q_high >= m_prior.ln_f_high - step;
  out.bounded = !open_low && !open_high && m_flowing > 0 && m_flowing < m_runs;
  if (m_flowing == 0) {
    out.reason = "no run flows: f_c lies above the forces run";
  } else if (m_flowing == m_runs) {
    out.reason = "every run flows: f_c lies below the forces run";
  } else if (!out.bounded) {
    out.reason = std::string("the interval reaches the prior's ") + (open_low ? "lower" : "upper") + " end";
  }
  return out;
}

std::vector<double> F50Posterior::expected_variances(std::span<const double> beside,
                                                     std::span<const double> candidates) const {
  const std::size_t n = beside.size();
  if (n > 5) throw std::invalid_argument("expected_variances takes at most 5 forces beside a candidate");
  const std::size_t outcomes = std::size_t{1} << n;
  // Per outcome of the runs beside and per side of the candidate: posterior mass, first and
  // second moment of ln f_50, accumulated per candidate.
  const std::size_t row = 2 * outcomes;
  std::vector<double> mass(candidates.size() * row, 0.0), first(mass.size(), 0.0), second(mass.size(), 0.0);
  std::vector<double> context(outcomes);
  // Cells this far below the largest hold no mass that moves a variance.
  const double floor = 1e-12 * *std::max_element(m_weight.begin(), m_weight.end());
  for (std::size_t i = 0; i < m_mu.size(); ++i) {
    const double mu = m_mu[i];
    for (std::size_t k = 0; k < m_w.size(); ++k) {
      const double weight = m_weight[i * m_w.size() + k];
      if (weight < floor) continue;
      for (std::size_t y = 0; y < outcomes; ++y) context[y] = weight;
      for (std::size_t j = 0; j < n; ++j) {
        const double p = sigmoid((beside[j] - mu) / m_w[k]);
        for (std::size_t y = 0; y < outcomes; ++y) context[y] *= (y >> j & 1U) ? p : 1.0 - p;
      }
      for (std::size_t c = 0; c < candidates.size(); ++c) {
        const double p = sigmoid((candidates[c] - mu) / m_w[k]);
        double* m = &mass[c * row];
        double* m1 = &first[c * row];
        double* m2 = &second[c * row];
        for (std::size_t y = 0; y < outcomes; ++y) {
          const double flows = context[y] * p, stays = context[y] - flows;
          m[2 * y] += stays;
          m[2 * y + 1] += flows;
          m1[2 * y] += stays * mu;
          m1[2 * y + 1] += flows * mu;
          m2[2 * y] += stays * mu * mu;
          m2[2 * y + 1] += flows * mu * mu;
        }
      }
    }
  }
  std::vector<double> out(candidates.size(), 0.0);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    for (std::size_t y = 0; y < row; ++y) {
      const double m = mass[c * row + y];
      if (m <= 0.0) continue;
      const double mean = first[c * row + y] / m;
      out[c] += second[c * row + y] - m * mean * mean;
    }
  }
  return out;
}

double F50Posterior::expected_variance(std::span<const double> ln_f) const {
  if (ln_f.empty()) {
    const auto v = expected_variances({}, std::vector<double>{m_prior.ln_f_high + 1e3});
    return v.front();  // a run so far out teaches nothing: the variance now
  }
  return expected_variances(ln_f.first(ln_f.size() - 1), ln_f.last(1)).front();
}

F50Estimate estimate_f50(const std::vector<SampleRun>& runs, const F50Prior& prior) {
  return F50Posterior(runs, prior).estimate();
}

}  // namespace jamflow::analysis
