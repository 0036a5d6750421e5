// The paper's model with round numbers, which the analysis tests draw their synthetic data from:
// Pi = B (phi0 - phi_c), f_c = 2 mu_s Pi/(rho_s phi0 H) (Eq:fc), and Q = H^2 sqrt(dphi) alpha
// (beta x - 1)^2 above f_c with x = f H/dphi, beta = 1/x_c.
#pragma once

#include <cmath>

#include "jamflow/analysis/analysis.hpp"

namespace jamflow::analysis::test_model {

namespace ja = jamflow::analysis;

inline constexpr double k_B = 0.4, k_phi_c = 0.843, k_mu_s = 0.1;

inline double model_fc(double phi0, double H) { return ja::continuum_fc(k_mu_s, k_B * (phi0 - k_phi_c), phi0, H); }

inline double model_Q(double phi0, double H, double f) {
  const double dphi = phi0 - k_phi_c;
  const double fc = model_fc(phi0, H);
  if (f <= fc) return 0.0;
  const double xc = fc * H / dphi;
  const double beta = 1.0 / xc, alpha = 0.05;
  const double x = f * H / dphi;
  return H * H * std::sqrt(dphi) * alpha * (beta * x - 1.0) * (beta * x - 1.0);
}

}  // namespace jamflow::analysis::test_model
