// Tests of the continuum solver: closed forms of the uniform-phi problem, symmetry and the
// boundary condition, and convergence to the paper's small-eps asymptotics (Eq:le to Eq:Qe).
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/analysis/continuum_model.hpp"

namespace ja = jamflow::analysis;

namespace {

// B and phi_c are the paper's (Appendix A), rho_s = 4/pi and d = (1 + 1.4)/2 its units; the
// paper gives no mu_s, mu_2, I_0, so these are round illustrative values.
ja::ContinuumParams paper_params() {
  ja::ContinuumParams p;
  p.mu_s = 0.1;
  p.mu_2 = 0.3;
  p.I_0 = 0.3;
  p.B = 0.4;
  p.phi_c = 0.843;
  return p;
}

const ja::ContinuumChannel k_channel{0.85, 200.0, std::nullopt};

double fc_formula(const ja::ContinuumParams& p, const ja::ContinuumChannel& c) {
  return 2.0 * p.mu_s * p.B * (c.phi0 - p.phi_c) / (p.rho_s * c.phi0 * c.H);  // Eq:fc
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

}  // namespace

TEST(ContinuumModel, CriticalForceIsWherePlugYieldsAtPlates) {
  const auto p = paper_params();
  for (double H : {20.0, 40.0, 200.0, 400.0}) {
    for (double phi0 : {0.845, 0.85, 0.9}) {
      const ja::ContinuumChannel c{phi0, H, std::nullopt};
      EXPECT_LT(rel(ja::continuum_critical_force(p, c), fc_formula(p, c)), 1e-12) << phi0 << " " << H;
    }
  }
  // A measured Pi replaces B (phi0 - phi_c).
  const ja::ContinuumChannel measured{0.85, 40.0, 0.01};
  EXPECT_LT(rel(ja::continuum_critical_force(p, measured), 2.0 * 0.1 * 0.01 / (p.rho_s * 0.85 * 40.0)), 1e-12);
}

TEST(ContinuumModel, JammedAtAndBelowFcWithZeroFlux) {
  const auto p = paper_params();
  const double fc = ja::continuum_critical_force(p, k_channel);
  for (double f : {0.0, 0.5 * fc, 0.999 * fc, fc}) {
    const auto s = ja::solve_continuum(p, k_channel, f);
    ASSERT_TRUE(s.ok) << s.reason;
    EXPECT_FALSE(s.flowing);
    EXPECT_EQ(s.Q, 0.0);
    EXPECT_EQ(s.U_M, 0.0);
    EXPECT_DOUBLE_EQ(s.plug_half_width, 100.0);
    for (double u : s.u) EXPECT_EQ(u, 0.0);
    EXPECT_LE(s.mu_plate, p.mu_s * (1.0 + 1e-12));
  }
  const auto above = ja::solve_continuum(p, k_channel, 1.001 * fc);
  ASSERT_TRUE(above.ok);
  EXPECT_TRUE(above.flowing);
  EXPECT_GT(above.Q, 0.0);
}

// Uniform phi: mu = k z with k = rho_s phi0 f/P, so with c = sqrt(P/rho_s) I_0/d and D = mu_2 - mu_s,
// U_M = (c/k) [-(mu_p - mu_s) + D ln(D/(mu_2 - mu_p))] and
// Q = 2 rho_s phi0 (c/k^2) [mu_2 D ln(D/t_p) - (mu_2 + D)(D - t_p) + (D^2 - t_p^2)/2], t_p = mu_2 - mu_p.
TEST(ContinuumModel, UniformPhiMatchesClosedForm) {
  const auto p = paper_params();
  const double fc = fc_formula(p, k_channel);
  const double P = p.B * (k_channel.phi0 - p.phi_c);
  for (double ratio : {1.01, 1.3, 2.0, 2.9}) {
    const double f = ratio * fc;
    const auto s = ja::solve_continuum(p, k_channel, f);
    ASSERT_TRUE(s.ok) << s.reason;
    const double k = p.rho_s * k_channel.phi0 * f / P;
    const double c = std::sqrt(P / p.rho_s) * p.I_0 / p.d;
    const double mu_p = k * 0.5 * k_channel.H;
    const double D = p.mu_2 - p.mu_s, tp = p.mu_2 - mu_p;
    const double U_M = c / k * (-(mu_p - p.mu_s) + D * std::log(D / tp));
    const double Q = 2.0 * p.rho_s * k_channel.phi0 * c / (k * k) *
                     (p.mu_2 * D * std::log(D / tp) - (p.mu_2 + D) * (D - tp) + 0.5 * (D * D - tp * tp));
    EXPECT_NEAR(s.mu_plate, mu_p, 1e-12 * mu_p);
    EXPECT_LT(rel(s.U_M, U_M), 1e-9) << ratio;
    EXPECT_LT(rel(s.Q, Q), 1e-8) << ratio;
    EXPECT_LT(rel(s.plug_half_width, p.mu_s / k), 1e-12);
    EXPECT_NEAR(s.mean_phi, k_channel.phi0, 1e-12);
  }
}

TEST(ContinuumModel, ProfileIsSymmetricWithZeroVelocityAtPlates) {
  auto p = paper_params();
  for (double b : {0.0, 0.5}) {
    p.dilatancy = b;
    const auto s = ja::solve_continuum(p, k_channel, 1.5 * fc_formula(p, k_channel));
    ASSERT_TRUE(s.ok) << s.reason;
    const std::size_t n = s.z.size();
    ASSERT_GT(n, 100u);
    EXPECT_DOUBLE_EQ(s.z.front(), -100.0);
    EXPECT_DOUBLE_EQ(s.z.back(), 100.0);
    EXPECT_EQ(s.u.front(), 0.0);
    EXPECT_EQ(s.u.back(), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      if (i + 1 < n) {
        EXPECT_LT(s.z[i], s.z[i + 1]);
      }
      EXPECT_DOUBLE_EQ(s.z[i], -s.z[n - 1 - i]);
      EXPECT_DOUBLE_EQ(s.u[i], s.u[n - 1 - i]);
      EXPECT_DOUBLE_EQ(s.sigma[i], -s.sigma[n - 1 - i]);
      EXPECT_GE(s.u[i], 0.0);
      EXPECT_LE(s.u[i], s.U_M);
      // The plug: no shear where mu <= mu_s; shear where mu > mu_s.
      if (s.mu[i] < p.mu_s * (1.0 - 1e-9)) {
        EXPECT_EQ(s.shear_rate[i], 0.0);
      }
      if (s.mu[i] > p.mu_s * (1.0 + 1e-9)) {
        EXPECT_GT(s.shear_rate[i], 0.0);
      }
    }
  }
}

// The asymptotics with (mu_2 - mu_s): relative errors of l, U_M, Q, the profile and the collapse
// function are O(eps) and shrink with eps. Uniform phi: below 2 eps (l = (H/2) eps/(1 + eps)
// exactly, Q = rho_s phi0 U_M (H - 2 l/3) to the next order). Dilatant (b = 0.5): below 12 eps;
// the second-order shift of phi_S moves P_b = B (phi_S - phi_c) by a relative
// (phi_S - phi0)/(phi0 - phi_c), large at phi0 - phi_c = 0.007, so the O(eps) coefficient is ~10.
TEST(ContinuumModel, ReproducesSmallEpsAsymptotics) {
  auto p = paper_params();
  for (double b : {0.0, 0.5}) {
    p.dilatancy = b;
    const double C = b == 0.0 ? 2.0 : 12.0;
    double previous_U = 1.0, previous_Q = 1.0;
    for (double eps : {0.08, 0.04, 0.02, 0.01, 0.005}) {
      const double f = fc_formula(p, k_channel) * (1.0 + eps);
      const auto s = ja::solve_continuum(p, k_channel, f);
      const auto a = ja::continuum_asymptotics(p, k_channel, f);
      ASSERT_TRUE(s.ok) << s.reason;
      EXPECT_NEAR(s.eps, eps, 1e-9);
      EXPECT_LT(rel(s.fluid_width, 0.5 * k_channel.H * eps), C * eps) << "Eq:le b=" << b << " eps=" << eps;
      const double err_U = rel(s.U_M, a.U_M), err_Q = rel(s.Q, a.Q);
      EXPECT_LT(err_U, C * eps) << "Eq:umaxe b=" << b << " eps=" << eps;
      EXPECT_LT(err_Q, C * eps) << "Eq:Qe b=" << b << " eps=" << eps;
      EXPECT_LT(err_U, previous_U);
      EXPECT_LT(err_Q, previous_Q);
      previous_U = err_U;
      previous_Q = err_Q;
      // U_M proportional to eps^2: U_M/eps^2 tends to U~_M.
      EXPECT_GT(s.U_M, 0.0);
      double worst = 0.0;
      for (std::size_t i = 0; i < s.z.size(); ++i) {
        worst = std::max(worst, std::abs(s.u[i] - ja::asymptotic_velocity(a, k_channel.H, s.z[i])) / a.U_M);
      }
      EXPECT_LT(worst, C * eps) << "Eq:ue b=" << b << " eps=" << eps;
      // Collapse function of Eq:scaling: y = Q/(H^2 sqrt(dphi)), x = f H/dphi, Q(x) = alpha (beta x - 1)^2.
      const double dphi = k_channel.phi0 - p.phi_c;
      const double y = s.Q / (k_channel.H * k_channel.H * std::sqrt(dphi));
      const double x = f * k_channel.H / dphi;
      const double collapse = a.alpha * std::pow(a.beta * x - 1.0, 2);
      EXPECT_LT(rel(y, collapse), C * eps) << "collapse b=" << b << " eps=" << eps;
      // The collapse is independent of H: the same x at another H gives the same y to O(eps).
      const ja::ContinuumChannel wide{k_channel.phi0, 400.0, std::nullopt};
      const auto s2 = ja::solve_continuum(p, wide, x * dphi / 400.0);
      ASSERT_TRUE(s2.ok);
      EXPECT_LT(rel(s2.Q / (400.0 * 400.0 * std::sqrt(dphi)), y), C * eps);
    }
  }
}

// Settles the sign: the first-order shear rate is mu_s I_0 sqrt(Pi/rho_s)/((mu_2 - mu_s) d) eps zeta
// (the appendix's Gamma^(1)), positive, not Eq:dg's (mu_s - mu_2).
TEST(ContinuumModel, FirstOrderShearRateHasMu2MinusMuS) {
  const auto p = paper_params();
  const double eps = 0.001;
  const double f = fc_formula(p, k_channel) * (1.0 + eps);
  const auto s = ja::solve_continuum(p, k_channel, f);
  ASSERT_TRUE(s.ok);
  const double Pi = p.B * (k_channel.phi0 - p.phi_c);
  const double gamma1 = p.mu_s * p.I_0 * std::sqrt(Pi / p.rho_s) / ((p.mu_2 - p.mu_s) * p.d);
  const double l = s.fluid_width;
  int checked = 0;
  for (std::size_t i = 0; i < s.z.size(); ++i) {
    const double zeta = (std::abs(s.z[i]) - 0.5 * k_channel.H + l) / l;
    if (zeta < 0.2) continue;
    EXPECT_GT(s.shear_rate[i], 0.0);
    EXPECT_LT(rel(s.shear_rate[i], gamma1 * eps * zeta), 3.0 * eps);
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// The paper's values at eps = 0.01 (the line of docs/continuum.md): U_M and Q within 2 eps = 2 %.
TEST(ContinuumModel, PaperValuesAtEpsOnePercent) {
  const auto p = paper_params();
  const double f = fc_formula(p, k_channel) * 1.01;
  const auto s = ja::solve_continuum(p, k_channel, f);
  const auto a = ja::continuum_asymptotics(p, k_channel, f);
  ASSERT_TRUE(s.ok);
  EXPECT_LT(rel(s.U_M, a.U_M), 0.02);
  EXPECT_LT(rel(s.Q, a.Q), 0.02);
}

// Appendix: phi_S = phi0 + O(eps^2) and P_b = Pi(phi0) + O(eps^2); the mean packing stays phi0
// (Eq:phi) and the sheared layers are dilated (phi < phi_S where I > 0).
TEST(ContinuumModel, DilatantPackingKeepsMeanAndPlugShiftIsSecondOrder) {
  auto p = paper_params();
  p.dilatancy = 0.5;
  std::vector<double> shift;
  for (double eps : {0.04, 0.02, 0.01}) {
    const auto s = ja::solve_continuum(p, k_channel, fc_formula(p, k_channel) * (1.0 + eps));
    ASSERT_TRUE(s.ok) << s.reason;
    EXPECT_NEAR(s.mean_phi, k_channel.phi0, 1e-9);
    EXPECT_GT(s.phi_S, k_channel.phi0);
    for (std::size_t i = 0; i < s.z.size(); ++i) {
      if (s.shear_rate[i] > 0.0) {
        EXPECT_LT(s.phi[i], s.phi_S);
      }
    }
    shift.push_back((s.phi_S - k_channel.phi0) / (eps * eps));
  }
  // (phi_S - phi0)/eps^2 tends to a constant: halving eps changes it by well under a factor 2.
  EXPECT_LT(std::abs(shift[2] / shift[1] - 1.0), 0.1);
  EXPECT_LT(std::abs(shift[1] / shift[0] - 1.0), 0.2);
  // The dilated layer carries less mass than the uniform one at the same force.
  auto uniform = p;
  uniform.dilatancy = 0.0;
  const double f = fc_formula(p, k_channel) * 1.5;
  EXPECT_LT(ja::solve_continuum(p, k_channel, f).Q, ja::solve_continuum(uniform, k_channel, f).Q);
}

TEST(ContinuumModel, NoSteadyFlowOnceMuReachesMu2) {
  const auto p = paper_params();
  const double fc = fc_formula(p, k_channel);
  const auto s = ja::solve_continuum(p, k_channel, fc * p.mu_2 / p.mu_s * 1.01);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.reason.find("mu_2"), std::string::npos) << s.reason;
  EXPECT_TRUE(ja::solve_continuum(p, k_channel, fc * p.mu_2 / p.mu_s * 0.99).ok);
}

TEST(ContinuumModel, BadInputNamesFieldAndRange) {
  auto expect_message = [](auto call, const std::string& start) {
    try {
      call();
      ADD_FAILURE() << "no throw for " << start;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(start, 0), 0u) << e.what();
    }
  };
  auto p = paper_params();
  p.mu_2 = 0.05;
  expect_message([&] { ja::solve_continuum(p, k_channel, 1e-5); }, "mu_2 must be in (mu_s, 10]");
  p = paper_params();
  expect_message([&] { ja::solve_continuum(p, {0.84, 200.0, std::nullopt}, 1e-5); }, "phi0 must be in (phi_c, 1)");
  expect_message([&] { ja::solve_continuum(p, {0.85, -1.0, std::nullopt}, 1e-5); }, "H must be in (0, 1e6]");
  expect_message([&] { ja::solve_continuum(p, k_channel, -1.0); }, "f must be in [0, 10]");
  p.I_0 = 0.0;
  expect_message([&] { ja::solve_continuum(p, k_channel, 1e-5); }, "I_0 must be in (0, 1000]");
}

TEST(ContinuumModel, FrictionOfInertialNumberInvertsEqMcI) {
  const auto p = paper_params();
  for (double I : {0.0, 1e-4, 0.01, 0.3, 5.0}) {
    const double mu = ja::friction_of_inertial_number(p, I);
    EXPECT_GE(mu, p.mu_s);
    EXPECT_LT(mu, p.mu_2);
    EXPECT_NEAR(ja::inertial_number_of_friction(p, mu), I, 1e-12 * (1.0 + I));
  }
}
