// Local mu(I) points from measured profiles, and the Levenberg-Marquardt fit of mu_s, mu_2, I_0.
#include "jamflow/analysis/continuum_fit.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>

namespace jamflow::analysis {

namespace {

// Residual of a step that leaves the model's domain (no steady flow): large, so LM refuses it.
constexpr double k_outside_residual = 1e6;
// RK4 steps per sheared layer inside the fit: Q to about 1e-9 relative, far below any data.
constexpr int k_fit_layer_steps = 200;

// The fit variables: (ln mu_s, ln(mu_2 - mu_s), ln I_0), so every trial keeps 0 < mu_s < mu_2, I_0 > 0.
ContinuumParams with_theta(ContinuumParams p, const Eigen::Vector3d& t) {
  p.mu_s = std::exp(t(0));
  p.mu_2 = p.mu_s + std::exp(t(1));
  p.I_0 = std::exp(t(2));
  return p;
}

bool in_domain(const ContinuumParams& p) {
  return p.mu_s > 0.0 && p.mu_s <= 10.0 && p.mu_2 > p.mu_s && p.mu_2 <= 10.0 && p.I_0 > 0.0 && p.I_0 <= 1000.0;
}

using ResidualFn = std::function<Eigen::VectorXd(const Eigen::Vector3d&)>;

struct LmResult {
  Eigen::Vector3d theta;
  double cost = std::numeric_limits<double>::infinity();
  bool converged = false;
  int iterations = 0;
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
};

Eigen::MatrixXd jacobian(const ResidualFn& f, const Eigen::Vector3d& t, const Eigen::VectorXd& r0) {
  Eigen::MatrixXd J(r0.size(), 3);
  for (int k = 0; k < 3; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(t(k)));
    Eigen::Vector3d tp = t, tm = t;
    tp(k) += h;
    tm(k) -= h;
    J.col(k) = (f(tp) - f(tm)) / (2.0 * h);
  }
  return J;
}

LmResult levenberg_marquardt(const ResidualFn& f, Eigen::Vector3d t, int max_iterations) {
  LmResult out;
  Eigen::VectorXd r = f(t);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 1; it <= max_iterations; ++it) {
    out.iterations = it;
    const Eigen::MatrixXd J = jacobian(f, t, r);
    const Eigen::Matrix3d JtJ = J.transpose() * J;
    const Eigen::Vector3d g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 30 && !improved; ++tries) {
      Eigen::Matrix3d A = JtJ;
      for (int k = 0; k < 3; ++k) A(k, k) += lambda * std::max(JtJ(k, k), 1e-12);
      const Eigen::Vector3d step = A.ldlt().solve(-g);
      if (!step.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      const Eigen::Vector3d trial = t + step;
      const Eigen::VectorXd r_trial = f(trial);
      const double cost_trial = r_trial.squaredNorm();
      if (cost_trial < cost) {
        const double drop = cost - cost_trial;
        t = trial;
        r = r_trial;
        lambda = std::max(lambda / 3.0, 1e-12);
        improved = true;
        if (drop <= 1e-12 * std::max(cost_trial, 1e-300) && step.norm() < 1e-8 * (1.0 + t.norm())) {
          cost = cost_trial;
          out.converged = true;
        }
        cost = cost_trial;
      } else {
        lambda *= 4.0;
      }
    }
    // No step lowers the cost: a minimum to the precision of the residuals when the gradient is
    // small against the cost.
    if (!improved) {
      out.converged = g.norm() <= 1e-6 * (1.0 + cost) || lambda > 1e10;
      break;
    }
    if (out.converged) break;
  }
  out.theta = t;
  out.cost = cost;
  out.r = r;
  out.J = jacobian(f, t, r);
  return out;
}

double mu_model(const ContinuumParams& p, double I) { return friction_of_inertial_number(p, I); }

}  // namespace

std::vector<LocalRheologyPoint> local_rheology_points(const ProfileColumns& c, double rho_s, double d,
                                                      const LocalRheologyOptions& options) {
  const std::size_t n = c.z.size();
  if (c.u.size() != n || c.sigma_xz.size() != n || c.sigma_zz.size() != n) {
    throw std::invalid_argument("profile columns z, u, sigma_xz, sigma_zz must have the same length");
  }
  std::vector<LocalRheologyPoint> out;
  const std::size_t skip = static_cast<std::size_t>(std::max(options.plate_bins, 1));
  if (n < 2 * skip + 1) return out;
  for (std::size_t i = skip; i + skip < n; ++i) {
    LocalRheologyPoint q;
    q.z = c.z[i];
    const double dz = c.z[i + 1] - c.z[i - 1];
    if (!(dz > 0.0)) continue;
    q.shear_rate = std::abs(c.u[i + 1] - c.u[i - 1]) / dz;
    q.p = c.sigma_zz[i];
    if (!(q.p > 0.0) || !std::isfinite(q.shear_rate) || !std::isfinite(c.sigma_xz[i])) continue;
    q.mu = std::abs(c.sigma_xz[i]) / q.p;
    q.I = q.shear_rate * d / std::sqrt(q.p / rho_s);
    if (q.I >= options.min_I) out.push_back(q);
  }
  return out;
}

ContinuumParams fitted_params(const ContinuumParams& fixed, const ContinuumFit& fit) {
  ContinuumParams p = fixed;
  p.mu_s = fit.mu_s;
  p.mu_2 = fit.mu_2;
  p.I_0 = fit.I_0;
  return p;
}

ContinuumFit fit_continuum(const ContinuumFitInput& input) {
  ContinuumFit fit;
  std::vector<FluxSample> flux;
  for (const auto& s : input.flux) {
    if (s.f > 0.0 && s.Pi > 0.0 && s.H > 0.0 && s.phi0 > input.fixed.phi_c && std::isfinite(s.Q)) flux.push_back(s);
  }
  const auto& rheology = input.rheology;
  fit.rheology_points = static_cast<int>(rheology.size());
  fit.flux_points = static_cast<int>(flux.size());
  const int n = fit.rheology_points + fit.flux_points;
  if (n < 3) {
    fit.reason = "the fit needs at least 3 data (local mu(I) points and Q(f) points), got " + std::to_string(n);
    return fit;
  }

  // Rough start from the data: mu_s from the lowest local friction or from the smallest
  // flowing force (Eq:fc), mu_2 above every local friction and every f/f_c.
  double mu_s0 = 0.0, mu_max = 0.0;
  if (!rheology.empty()) {
    mu_s0 = rheology.front().mu;
    for (const auto& q : rheology) {
      mu_s0 = std::min(mu_s0, q.mu);
      mu_max = std::max(mu_max, q.mu);
    }
  }
  double fc_guess = 0.0, f_max = 0.0;
  const ContinuumParams& fixed = input.fixed;
  for (const auto& s : flux) {
    if (s.Q > flux_threshold(s.H) && (fc_guess == 0.0 || s.f < fc_guess)) fc_guess = s.f;
  }
  for (const auto& s : flux) {
    if (s.Q > flux_threshold(s.H)) {
      const double mu_from_fc = s.f * fixed.rho_s * s.phi0 * s.H / (2.0 * s.Pi);  // Eq:fc for the smallest flowing f
      if (s.f == fc_guess) mu_s0 = mu_s0 > 0.0 ? std::min(mu_s0, 0.9 * mu_from_fc) : 0.9 * mu_from_fc;
      f_max = std::max(f_max, s.f);
    }
  }
  if (!(mu_s0 > 0.0)) mu_s0 = 0.1;
  const double ratio = fc_guess > 0.0 ? f_max / (fc_guess / 0.9) : 1.0;
  const double mu_20 = std::max({mu_max + 0.05, 1.5 * mu_s0 * ratio, mu_s0 + 0.05});

  auto flux_residuals = [&](const ContinuumParams& p, Eigen::VectorXd& r, Eigen::Index offset) {
    for (std::size_t j = 0; j < flux.size(); ++j) {
      const auto& s = flux[j];
      const double floor = input.flux_abs_floor_coefficient * s.H * s.H;
      const double dQ = std::sqrt(s.Q_err * s.Q_err + std::pow(input.flux_rel_floor * s.Q, 2) + floor * floor);
      const auto sol = solve_continuum(p, {s.phi0, s.H, s.Pi}, s.f, {k_fit_layer_steps, false});
      r(offset + static_cast<Eigen::Index>(j)) = sol.ok ? (sol.Q - s.Q) / dQ : k_outside_residual;
    }
  };

  // delta_mu from the local points alone.
  fit.delta_mu = 0.02;
  if (rheology.size() >= 4) {
    const ResidualFn rheology_only = [&](const Eigen::Vector3d& t) {
      const ContinuumParams p = with_theta(fixed, t);
      Eigen::VectorXd r(static_cast<Eigen::Index>(rheology.size()));
      for (std::size_t i = 0; i < rheology.size(); ++i)
        r(static_cast<Eigen::Index>(i)) = mu_model(p, rheology[i].I) - rheology[i].mu;
      return r;
    };
    double best = std::numeric_limits<double>::infinity();
    for (double I0 : {0.03, 0.3, 3.0}) {
      const auto lm = levenberg_marquardt(
          rheology_only, Eigen::Vector3d(std::log(mu_s0), std::log(mu_20 - mu_s0), std::log(I0)), input.max_iterations);
      best = std::min(best, lm.cost);
    }
    fit.delta_mu = std::max(1e-3, std::sqrt(best / static_cast<double>(rheology.size())));
  }

  const ResidualFn residuals = [&](const Eigen::Vector3d& t) {
    const ContinuumParams p = with_theta(fixed, t);
    Eigen::VectorXd r(n);
    if (!in_domain(p)) {
      r.setConstant(k_outside_residual);
      return r;
    }
    for (std::size_t i = 0; i < rheology.size(); ++i) {
      r(static_cast<Eigen::Index>(i)) = (mu_model(p, rheology[i].I) - rheology[i].mu) / fit.delta_mu;
    }
    flux_residuals(p, r, static_cast<Eigen::Index>(rheology.size()));
    return r;
  };

  LmResult best;
  bool have_converged = false;
  for (double I0 : {0.03, 0.3, 3.0}) {
    const auto lm = levenberg_marquardt(
        residuals, Eigen::Vector3d(std::log(mu_s0), std::log(mu_20 - mu_s0), std::log(I0)), input.max_iterations);
    const bool better = (lm.converged && !have_converged) || (lm.converged == have_converged && lm.cost < best.cost);
    if (better) {
      best = lm;
      have_converged = lm.converged;
    }
    fit.iterations += lm.iterations;
  }

  const ContinuumParams p = with_theta(fixed, best.theta);
  fit.mu_s = p.mu_s;
  fit.mu_2 = p.mu_2;
  fit.I_0 = p.I_0;
  fit.chi2 = best.cost;
  fit.chi2_reduced = n > 3 ? best.cost / static_cast<double>(n - 3) : 0.0;
  fit.converged = best.converged;
  if (!best.converged) {
    fit.reason = "the fit did not converge within " + std::to_string(input.max_iterations) +
                 " Levenberg-Marquardt iterations from any start (best chi^2 " + std::to_string(best.cost) + ")";
    return fit;
  }
  if (best.cost >= k_outside_residual) {
    fit.reason = "the fit ended outside the model's domain: no steady flow at some measured force";
    return fit;
  }
  const Eigen::Matrix3d JtJ = best.J.transpose() * best.J;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(JtJ);
  const double smallest = eig.eigenvalues().minCoeff(), largest = eig.eigenvalues().maxCoeff();
  if (!(smallest > 1e-13 * largest) || !(largest > 0.0)) {
    fit.reason = "the data do not determine mu_s, mu_2 and I_0 together (J^T J is singular: condition " +
                 std::to_string(largest / std::max(smallest, 1e-300)) +
                 "); add local mu(I) points or forces further above f_c";
    return fit;
  }
  const double s2 = n > 3 ? fit.chi2_reduced : 1.0;
  const Eigen::Matrix3d cov_theta = s2 * JtJ.inverse();
  Eigen::Matrix3d G = Eigen::Matrix3d::Zero();  // d(mu_s, mu_2, I_0)/d theta
  G(0, 0) = p.mu_s;
  G(1, 0) = p.mu_s;
  G(1, 1) = p.mu_2 - p.mu_s;
  G(2, 2) = p.I_0;
  const Eigen::Matrix3d cov = G * cov_theta * G.transpose();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) fit.covariance[a][b] = cov(a, b);
  }
  fit.mu_s_err = std::sqrt(std::max(0.0, cov(0, 0)));
  fit.mu_2_err = std::sqrt(std::max(0.0, cov(1, 1)));
  fit.I_0_err = std::sqrt(std::max(0.0, cov(2, 2)));
  fit.ok = true;
  return fit;
}

}  // namespace jamflow::analysis
