// Tests of the continuum fit: local mu(I) from profiles, and recovery of known mu_s, mu_2, I_0
// from synthetic data made by the solver with noise.
#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/analysis/continuum_fit.hpp"

namespace ja = jamflow::analysis;

namespace {

ja::ContinuumParams truth() {
  ja::ContinuumParams p;
  p.mu_s = 0.12;
  p.mu_2 = 0.35;
  p.I_0 = 0.2;
  p.B = 0.4;
  p.phi_c = 0.80;
  return p;
}

struct Synthetic {
  std::vector<ja::LocalRheologyPoint> rheology;
  std::vector<ja::FluxSample> flux;
};

// Q(f) at two channels with relative noise q_noise, and local mu(I) points taken from the
// solver's profiles (every 25th node of the sheared layers) with mu noise mu_noise.
Synthetic make_data(const ja::ContinuumParams& p, double q_noise, double mu_noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Synthetic out;
  for (const ja::ContinuumChannel c :
       {ja::ContinuumChannel{0.85, 40.0, std::nullopt}, ja::ContinuumChannel{0.82, 40.0, std::nullopt}}) {
    const double fc = ja::continuum_critical_force(p, c);
    const double Pi = ja::channel_pressure(p, c);
    for (double ratio : {0.8, 1.1, 1.25, 1.5, 1.8, 2.2}) {
      const auto s = ja::solve_continuum(p, c, ratio * fc);
      EXPECT_TRUE(s.ok) << s.reason;
      const double Q = s.Q * (1.0 + q_noise * gauss(rng));
      out.flux.push_back({c.phi0, c.H, ratio * fc, Q, q_noise * s.Q, Pi});
      for (std::size_t i = 0; i < s.z.size(); i += 25) {
        if (!(s.shear_rate[i] > 0.0)) continue;
        ja::LocalRheologyPoint q;
        q.z = s.z[i];
        q.shear_rate = s.shear_rate[i];
        q.p = s.P_b;
        q.I = q.shear_rate * p.d / std::sqrt(q.p / p.rho_s);
        q.mu = s.mu[i] + mu_noise * gauss(rng);
        out.rheology.push_back(q);
      }
    }
  }
  return out;
}

ja::ContinuumFitInput input_of(const Synthetic& data) {
  ja::ContinuumFitInput in;
  in.fixed = truth();
  in.fixed.mu_s = in.fixed.mu_2 = in.fixed.I_0 = 0.0;  // not used by the fit
  in.rheology = data.rheology;
  in.flux = data.flux;
  return in;
}

}  // namespace

TEST(ContinuumFit, LocalRheologyFromProfiles) {
  // u = a (H/2 - |z|) (constant shear rate a), sigma_xz = -c z, sigma_zz = P.
  const double a = 2e-3, c = 1e-4, P = 0.01, rho = ja::k_rho_s, d = 1.2;
  ja::ProfileColumns cols;
  for (int i = 0; i < 40; ++i) {
    const double z = -19.5 + i;
    cols.z.push_back(z);
    cols.u.push_back(a * (20.0 - std::abs(z)));
    cols.sigma_xz.push_back(-c * z);
    cols.sigma_zz.push_back(P);
  }
  const auto points = ja::local_rheology_points(cols, rho, d, {1e-4, 2});
  // 40 bins minus 2 at each plate; the two bins at z = +-0.5 straddle the kink (rate a/2).
  ASSERT_EQ(points.size(), 36u);
  for (const auto& q : points) {
    if (std::abs(q.z) < 1.0) continue;
    EXPECT_NEAR(q.shear_rate, a, 1e-15);
    EXPECT_NEAR(q.mu, c * std::abs(q.z) / P, 1e-12);
    EXPECT_NEAR(q.I, a * d / std::sqrt(P / rho), 1e-12);
  }
  cols.u.pop_back();
  EXPECT_THROW(ja::local_rheology_points(cols, rho, d), std::invalid_argument);
}

TEST(ContinuumFit, RecoversKnownParametersFromNoisyModelData) {
  const auto p = truth();
  int within = 0, trials = 0;
  for (unsigned seed : {1u, 2u, 3u}) {
    const auto data = make_data(p, 0.03, 0.005, seed);
    const auto fit = ja::fit_continuum(input_of(data));
    ASSERT_TRUE(fit.ok) << fit.reason;
    EXPECT_TRUE(fit.converged);
    EXPECT_EQ(fit.flux_points, 12);
    EXPECT_GT(fit.rheology_points, 20);
    // Errors are finite and small against the values.
    EXPECT_GT(fit.mu_s_err, 0.0);
    EXPECT_LT(fit.mu_s_err, 0.1 * p.mu_s);
    EXPECT_LT(fit.mu_2_err, 0.3 * p.mu_2);
    EXPECT_LT(fit.I_0_err, 0.5 * p.I_0);
    // Within 3 standard errors each.
    EXPECT_LT(std::abs(fit.mu_s - p.mu_s), 3.0 * fit.mu_s_err) << seed;
    EXPECT_LT(std::abs(fit.mu_2 - p.mu_2), 3.0 * fit.mu_2_err) << seed;
    EXPECT_LT(std::abs(fit.I_0 - p.I_0), 3.0 * fit.I_0_err) << seed;
    for (auto [value, err, true_value] :
         {std::tuple{fit.mu_s, fit.mu_s_err, p.mu_s}, std::tuple{fit.mu_2, fit.mu_2_err, p.mu_2},
          std::tuple{fit.I_0, fit.I_0_err, p.I_0}}) {
      within += std::abs(value - true_value) < err ? 1 : 0;
      ++trials;
    }
    EXPECT_NEAR(fit.delta_mu, 0.005, 0.002);
  }
  // About 68 % of the estimates lie within one standard error; at least a third of 9 must.
  EXPECT_GE(within, 3);
}

TEST(ContinuumFit, NoiselessDataAreFitExactly) {
  const auto p = truth();
  auto data = make_data(p, 0.0, 0.0, 1);
  for (auto& s : data.flux) s.Q_err = 1e-3 * s.Q + 1e-9;
  const auto fit = ja::fit_continuum(input_of(data));
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_NEAR(fit.mu_s, p.mu_s, 1e-5);
  EXPECT_NEAR(fit.mu_2, p.mu_2, 1e-4);
  EXPECT_NEAR(fit.I_0, p.I_0, 1e-4);
}

TEST(ContinuumFit, FluxAloneStillDeterminesTheParameters) {
  const auto p = truth();
  auto data = make_data(p, 0.02, 0.0, 4);
  data.rheology.clear();
  const auto fit = ja::fit_continuum(input_of(data));
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.rheology_points, 0);
  EXPECT_LT(std::abs(fit.mu_s - p.mu_s), 4.0 * fit.mu_s_err + 1e-9);
}

TEST(ContinuumFit, SaysWhenItDoesNotConverge) {
  auto in = input_of(make_data(truth(), 0.03, 0.005, 1));
  in.max_iterations = 1;
  const auto fit = ja::fit_continuum(in);
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.converged);
  EXPECT_NE(fit.reason.find("did not converge"), std::string::npos) << fit.reason;
}

TEST(ContinuumFit, TooFewDataIsNotOk) {
  ja::ContinuumFitInput in;
  in.fixed = truth();
  in.flux = {{0.85, 40.0, 1e-4, 0.5, 0.01, 0.02}};
  const auto fit = ja::fit_continuum(in);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("at least 3"), std::string::npos);
}
