// The two scaling collapses (Eq:scaling_fc and Eq:scaling), their quality and fits.
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

// ---- collapse quality ----

// One curve of a scaling plot (e.g. the points of one (phi0, H)), already in scaled variables.
struct Series {
  std::string label;
  std::vector<CurvePoint> points;  // x > 0, y > 0 are used; others are skipped
};

// Pairwise scatter about each other (a master-curve-free measure, after Bhattacharjee and Seno):
// every point (ln x, ln y) of series i whose ln x lies inside the ln x range of another series j
// is compared with series j's piecewise-linear interpolation in (ln x, ln y) at that ln x;
// the quality is the root mean square of these differences of ln y over all such (point, j)
// pairs. 0 is a perfect collapse; 0.1 means about 10 % scatter in y. nullopt when no pair of
// series overlaps in x.
struct CollapseQuality {
  std::optional<double> rms_log_scatter;
  std::int64_t comparisons = 0;
};
CollapseQuality collapse_quality(const std::vector<Series>& series);

// ---- phi_c to scale with ----

// One phi_c for every H, or each H its own (narrow channels jam at lower phi0: a finite-size
// shift of phi_c, Appendix A gives 0.8425 to 0.8430 for H = 200 to 400). per_H overrides common
// for the plate distances it names; implicit from a double, the single-phi_c case.
struct CriticalFraction {
  double common = 0.0;
  std::map<double, double> per_H;
  CriticalFraction(double phi_c) : common(phi_c) {}  // NOLINT(google-explicit-constructor)
  CriticalFraction(double phi_c, std::map<double, double> phi_c_per_H) : common(phi_c), per_H(std::move(phi_c_per_H)) {}
  double at(double H) const {
    const auto it = per_H.find(H);
    return it == per_H.end() ? common : it->second;
  }
};

// ---- the f_c collapse, Eq. Eq:scaling_fc ----

struct FcInput {
  double phi0 = 0.0;
  double H = 0.0;
  double f_c = 0.0;
  std::optional<double> Pi;  // Pi(phi0) measured (relaxed plate pressure); else from the fit
};
struct FcRow {
  double phi0 = 0.0, H = 0.0, dphi = 0.0, fcH = 0.0;
  std::optional<double> mu_s;  // f_c rho_s phi0 H/(2 Pi(phi0)), when Pi(phi0) > 0 is known
};
struct FcCollapse {
  std::vector<FcRow> rows;      // every input, sorted by (H, phi0)
  std::optional<double> slope;  // least squares of fcH = slope dphi through 0 (dphi > 0)
  std::optional<double> slope_err;
  int slope_points = 0;
  std::optional<double> slope_rms_log;  // RMS of ln(fcH/(slope dphi)) over the rows used
  CollapseQuality quality;              // series = one per H, x = dphi, y = fcH
  std::optional<double> mu_s_mean;      // mean and sample standard deviation of the rows' mu_s
  std::optional<double> mu_s_std;
  std::optional<double> mu_s_from_slope;  // slope rho_s phi_c/(2 B), when B is known
};
// B (optional) is the pressure-fit slope used both for Pi(phi0) = B (phi0 - phi_c) where a row
// has no measured Pi and for mu_s_from_slope (which takes phi_c.common).
FcCollapse fc_collapse(const std::vector<FcInput>& inputs, const CriticalFraction& phi_c, std::optional<double> B);

// ---- the flux collapse, Eq. Eq:scaling ----

struct FluxSeriesInput {
  double phi0 = 0.0;
  double H = 0.0;
  std::vector<FluxPoint> points;
  std::optional<double> f_c;  // the series' f_c, for the onset window of the alpha, beta fit
};
struct FluxRow {
  double phi0 = 0.0, H = 0.0, f = 0.0, Q = 0.0, x = 0.0, y = 0.0;
};
struct OnsetFit {
  bool ok = false;
  std::string reason;
  double alpha = 0.0, alpha_err = 0.0;
  double beta = 0.0, beta_err = 0.0;
  int points_used = 0;
  double eps_max = 0.0;  // rows used: 0 < (f - f_c)/f_c <= eps_max
};
struct FluxCollapse {
  std::vector<FluxRow> rows;  // series with phi0 > phi_c only, sorted by (phi0, H, f)
  CollapseQuality quality;    // one series per (phi0, H), points with Q > Q_th(H)
  OnsetFit onset;
};
// The onset fit: sqrt(y) = sqrt(alpha) (beta x - 1) is linear in x, sqrt(y) = a x + c with
// alpha = c^2 and beta = -a/c (c < 0 required); least squares over the rows of flowing points
// (Q > Q_th) with 0 < (f - f_c)/f_c <= eps_max, errors propagated from the fit covariance.
FluxCollapse flux_collapse(const std::vector<FluxSeriesInput>& inputs, const CriticalFraction& phi_c,
                           double eps_max = 1.0);

}  // namespace jamflow::analysis
