// f_50 and its 95 % credible interval: the grid posterior of a logistic band in ln f.
#include "jamflow/analysis/f50_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace jamflow::analysis {

namespace {

constexpr int k_mu_points = 121;
constexpr int k_w_points = 20;
// A coarse cell whose marginal is below this fraction of the largest one holds no mass for the
// fine pass.
constexpr double k_mass_floor = 1e-10;

// log(1 / (1 + exp(-z))), stable for any z.
double log_sigmoid(double z) { return z >= 0.0 ? -std::log1p(std::exp(-z)) : z - std::log1p(std::exp(z)); }
double sigmoid(double z) { return z >= 0.0 ? 1.0 / (1.0 + std::exp(-z)) : std::exp(z) / (1.0 + std::exp(z)); }

std::vector<double> linspace(double low, double high, int n) {
  std::vector<double> out(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) out[static_cast<std::size_t>(k)] = low + (high - low) * k / (n - 1);
  return out;
}

}  // namespace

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
    ++per_seed[r.seed];
    if (r.flows) ++m_flowing;
  }
  m_runs = static_cast<int>(runs.size());
  m_seeds = static_cast<int>(per_seed.size());
  fill(runs, prior.ln_f_low, prior.ln_f_high);
  if (runs.empty()) return;
  // The fine pass: the coarse cells that hold mass, one cell of margin each side.
  const auto marginal = mu_marginal();
  const double top = *std::max_element(marginal.begin(), marginal.end());
  std::size_t first = 0, last = marginal.size() - 1;
  while (first < last && marginal[first] < k_mass_floor * top) ++first;
  while (last > first && marginal[last] < k_mass_floor * top) --last;
  const double low = m_mu[first == 0 ? 0 : first - 1];
  const double high = m_mu[std::min(last + 1, m_mu.size() - 1)];
  fill(runs, low, high);
}

void F50Posterior::fill(const std::vector<SampleRun>& runs, double mu_low, double mu_high) {
  m_mu = linspace(mu_low, mu_high, k_mu_points);
  m_w.resize(k_w_points);
  for (int k = 0; k < k_w_points; ++k) {
    m_w[static_cast<std::size_t>(k)] =
        std::exp(std::log(m_prior.w_low) + (std::log(m_prior.w_high) - std::log(m_prior.w_low)) * k / (k_w_points - 1));
  }
  std::map<std::uint64_t, int> per_seed;
  for (const auto& r : runs) ++per_seed[r.seed];
  std::vector<double> ln_f, weight, side;
  for (const auto& r : runs) {
    ln_f.push_back(std::log(r.f));
    weight.push_back(1.0 / per_seed[r.seed]);
    side.push_back(r.flows ? 1.0 : -1.0);
  }
  m_weight.assign(m_mu.size() * m_w.size(), 0.0);
  for (std::size_t i = 0; i < m_mu.size(); ++i) {
    for (std::size_t k = 0; k < m_w.size(); ++k) {
      double log_l = 0.0;
      for (std::size_t r = 0; r < ln_f.size(); ++r) {
        log_l += weight[r] * log_sigmoid(side[r] * (ln_f[r] - m_mu[i]) / m_w[k]);
      }
      // p(w) proportional to w^(-1/2) on [w_low, w_high] (uniform in sqrt(w)): a log-spaced point
      // carries prior mass in proportion to sqrt(w).
      m_weight[i * m_w.size() + k] = log_l + 0.5 * std::log(m_w[k]);
    }
  }
  const double top = *std::max_element(m_weight.begin(), m_weight.end());
  double total = 0.0;
  for (auto& v : m_weight) total += (v = std::exp(v - top));
  for (auto& v : m_weight) v /= total;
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
