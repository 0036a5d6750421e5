// Fitting mu_s, mu_2 and I_0 of the continuum model to measured profiles and Q(f).
// Part of jamflow_analysis (see analysis.hpp for units, continuum_model.hpp for the model).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/continuum_model.hpp"

namespace jamflow::analysis {

// ---- local mu(I) from one result's profiles ----

// The binned columns of one result: velocity_profile.u and stress_profile.sigma_xz, sigma_zz on
// the same bin centres z (increasing).
struct ProfileColumns {
  std::vector<double> z, u, sigma_xz, sigma_zz;
};
struct LocalRheologyPoint {
  double z = 0.0;
  double shear_rate = 0.0;  // abs(du/dz), central difference of neighbouring bins
  double p = 0.0;           // sigma_zz
  double mu = 0.0;          // abs(sigma_xz)/sigma_zz (Def:mu)
  double I = 0.0;           // shear rate d/sqrt(p/rho_s) (Def:I)
};
struct LocalRheologyOptions {
  double min_I = 1e-3;  // below this the bin counts as plug (velocity noise dominates)
  int plate_bins = 2;   // bins next to each plate left out (wall layering, slip)
};
// Points of the sheared bins with p > 0 and I >= min_I. Throws std::invalid_argument when the
// columns differ in length.
std::vector<LocalRheologyPoint> local_rheology_points(const ProfileColumns& columns, double rho_s, double d,
                                                      const LocalRheologyOptions& options = {});

// ---- the fit ----

// One measured flux with the plate pressure the model uses for its (phi0, H).
struct FluxSample {
  double phi0 = 0.0, H = 0.0, f = 0.0, Q = 0.0, Q_err = 0.0;
  double Pi = 0.0;  // Pi(phi0) for the model (measured or from the pressure fit), > 0
};
struct ContinuumFitInput {
  ContinuumParams fixed;  // B, phi_c, rho_s, d, dilatancy are used as given; mu_s, mu_2, I_0 are not
  std::vector<LocalRheologyPoint> rheology;
  std::vector<FluxSample> flux;
  // delta Q^2 = Q_err^2 + (rel_floor Q)^2 + (abs_floor_coefficient H^2)^2: the block error of Q
  // understates the run-to-run scatter, and jammed runs show Q of a few 1e-3 (docs/analysis.md).
  double flux_rel_floor = 0.05;
  double flux_abs_floor_coefficient = 1e-6;
  int max_iterations = 300;
};
// Weighted least squares over both data sets by Levenberg-Marquardt in
// (ln mu_s, ln(mu_2 - mu_s), ln I_0), from three starts (I_0 = 0.03, 0.3, 3) keeping the best:
// residuals (mu(I_i) - mu_i)/delta_mu for the local points, with delta_mu the RMS residual of
// a fit to the local points alone (floor 1e-3; 0.02 when there are fewer than 4), and
// (Q(f_j) - Q_j)/delta_Q_j with Q(f) from solve_continuum. Errors: one standard error from the
// covariance s^2 (J^T J)^-1 in the fit variables, s^2 = chi^2/(n - 3), carried to
// (mu_s, mu_2, I_0) through the Jacobian of the change of variables.
// ok is false with fewer than 3 data, when J^T J is singular (the data do not determine the
// three parameters), or when no start converges within max_iterations (converged false, the
// best parameters still reported).
struct ContinuumFit {
  bool ok = false;
  bool converged = false;
  std::string reason;
  int iterations = 0;
  double mu_s = 0.0, mu_s_err = 0.0;
  double mu_2 = 0.0, mu_2_err = 0.0;
  double I_0 = 0.0, I_0_err = 0.0;
  std::array<std::array<double, 3>, 3> covariance{};  // (mu_s, mu_2, I_0)
  double chi2 = 0.0, chi2_reduced = 0.0;
  int rheology_points = 0, flux_points = 0;
  double delta_mu = 0.0;
};
ContinuumFit fit_continuum(const ContinuumFitInput& input);

// The fitted parameters merged into the fixed ones.
ContinuumParams fitted_params(const ContinuumParams& fixed, const ContinuumFit& fit);

}  // namespace jamflow::analysis
