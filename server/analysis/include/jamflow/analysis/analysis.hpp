// The paper's analysis as pure functions over measured points: f_c, the pressure fit, phi_c,
// both scaling collapses, and the step logic of the adaptive f_c search.
//
// Units are the kernel's (d0 = m0 = k = 1, so f0 = k d0/m0 = 1 and Q0 = sqrt(m0 k) = 1).
// Nothing here does I/O or touches the store; every function is deterministic. Functions
// return a result whose `ok`/`state` field says when the data do not allow an answer (too few
// points, no crossing); they throw std::invalid_argument only for arguments no data could make
// sensible (a negative tolerance, H <= 0).
//
// References to the paper (docs/../shared/paper/critical-scaling-paper.tex):
// - f_c rule, section "Flow near jamming": f_c is the force at which Q exceeds
//   Q_th = 1e-4 Q0 (H/d0)^2;
// - phi_c rule, Appendix "Pressure in the jammed state": phi_c is the phi0 at which P(f = 0)
//   exceeds P_th = 1e-5 f0/d0; the fit P = B (phi0 - phi_c) is Eq. Lim:Pi;
// - f_c = 2 mu_s Pi(phi0)/(rho_s phi0 H): Eq. Eq:fc, with rho_s = 4/pi (mass m0 = 1 of a disk of
//   diameter d0 = 1, so rho_s = m0/(pi d0^2/4));
// - f_c H = F(phi0 - phi_c): Eq. Eq:scaling_fc, with F(xi) = 2 mu_s B xi/(rho_s phi_c) linear;
// - Q/(H^2 sqrt(phi0 - phi_c)) = Q(f H/(phi0 - phi_c)): Eq. Eq:scaling, with
//   Q(x) = alpha (beta x - 1)^2 near onset.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace jamflow::analysis {

inline constexpr double k_flux_threshold_coefficient = 1e-4;  // Q_th = 1e-4 H^2
inline constexpr double k_pressure_threshold = 1e-5;          // P_th
inline constexpr double k_rho_s = 1.2732395447351628;         // 4/pi

// Q_th = 1e-4 H^2 (Q0 = d0 = 1). Throws std::invalid_argument for H <= 0.
double flux_threshold(double H);

// ---- threshold crossings (f_c and the threshold phi_c share the rule) ----

// One measured point of a curve y(x).
struct CurvePoint {
  double x = 0.0;
  double y = 0.0;
};

// The paper's threshold rule: `crossing` is the smallest x at which y > threshold; `below`
// is the largest x < crossing with y <= threshold, `above` equals crossing.
// state: "bracketed" (both known), "all_above" (no point at or below the threshold left of the
// crossing: the crossing is an upper bound), "all_below" (no point exceeds: crossing unset),
// "empty" (no points).
struct Crossing {
  std::string state = "empty";
  std::optional<double> crossing;
  std::optional<double> below;
  std::optional<double> above;
  double threshold = 0.0;
};
Crossing threshold_crossing(std::vector<CurvePoint> points, double threshold);

// A flux measurement Q(f) for one (phi0, H). Unstable points must be left out by the caller.
struct FluxPoint {
  double f = 0.0;
  double Q = 0.0;
  double Q_err = 0.0;
};

// f_c by the paper's rule for one (phi0, H); threshold = flux_threshold(H).
Crossing critical_force(double H, const std::vector<FluxPoint>& points);

// ---- pressure: P = B (phi0 - phi_c) ----

struct PressurePoint {
  double phi0 = 0.0;
  double P = 0.0;
  double P_err = 0.0;  // 0 when unknown
};

// Ordinary least squares of P = a + b phi0 over the points with P > P_th (the jammed side, where
// Eq. Lim:Pi applies) and phi0 in [fit_min, fit_max] when given; B = b, phi_c = -a/b.
// Uncertainties are one standard error from the residual variance s^2 (X^T X)^-1 with
// s^2 = RSS/(n - 2); phi_c_err propagates the full covariance of (a, b). With exactly 2 points
// the line is exact and the errors are 0. ok is false (reason says why) with fewer than 2
// points in range or B <= 0.
struct PressureFit {
  bool ok = false;
  std::string reason;
  double B = 0.0, B_err = 0.0;
  double phi_c = 0.0, phi_c_err = 0.0;
  double residual_rms = 0.0;
  int points_used = 0;
  double range_min = 0.0, range_max = 0.0;  // phi0 range of the points used
  double P_min = k_pressure_threshold;      // points need P > P_min
};
struct PressureFitOptions {
  std::optional<double> fit_min;
  std::optional<double> fit_max;
};
PressureFit fit_pressure(const std::vector<PressurePoint>& points, const PressureFitOptions& options = {});

// phi_c by the threshold rule: the smallest phi0 with P > P_th.
Crossing threshold_phi_c(const std::vector<PressurePoint>& points);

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
  std::vector<FcRow> rows;                 // every input, sorted by (H, phi0)
  std::optional<double> slope;             // least squares of fcH = slope dphi through 0 (dphi > 0)
  std::optional<double> slope_err;
  int slope_points = 0;
  std::optional<double> slope_rms_log;     // RMS of ln(fcH/(slope dphi)) over the rows used
  CollapseQuality quality;                 // series = one per H, x = dphi, y = fcH
  std::optional<double> mu_s_mean;         // mean and sample standard deviation of the rows' mu_s
  std::optional<double> mu_s_std;
  std::optional<double> mu_s_from_slope;   // slope rho_s phi_c/(2 B), when B is known
};
// B (optional) is the pressure-fit slope used both for Pi(phi0) = B (phi0 - phi_c) where a row
// has no measured Pi and for mu_s_from_slope.
FcCollapse fc_collapse(const std::vector<FcInput>& inputs, double phi_c, std::optional<double> B);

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
FluxCollapse flux_collapse(const std::vector<FluxSeriesInput>& series, double phi_c, double eps_max = 1.0);

// ---- the adaptive f_c search ----

// f_c = 2 mu_s Pi/(rho_s phi0 H) (Eq. Eq:fc).
double continuum_fc(double mu_s, double Pi, double phi0, double H);

struct FcSearchOptions {
  double rel_tol = 0.05;          // stop when (f_high - f_low)/f_c < rel_tol
  double bracket_factor = 2.0;    // first bracket [f_est/factor, f_est*factor]; expansion step
  double f_min = 1e-9;            // the search never goes outside [f_min, f_max]
  double f_max = 10.0;
  int max_jobs = 40;              // per (phi0, H), the f = 0 pressure job not counted
};
// Throws std::invalid_argument naming the field when an option is out of range.
void validate(const FcSearchOptions& options);

// What to do next for one (phi0, H), given the flux points measured so far (finished jobs
// only; the caller waits while any job of the series is still pending).
// state: "run" (submit next_f), "converged" (f_c, f_low, f_high final), "failed" (reason says
// why: the bracket left [f_min, f_max] or max_jobs was reached).
struct FcSearchStep {
  std::string state;
  std::vector<double> next_f;
  std::optional<double> f_low;   // largest jammed force below f_high
  std::optional<double> f_high;  // smallest flowing force (f_c by the paper's rule)
  std::optional<double> f_c;
  std::string reason;
};
FcSearchStep fc_search_step(const FcSearchOptions& options, double H, double f_estimate,
                            const std::vector<FluxPoint>& points);

// Points a uniform grid in log f would need to reach the same resolution over the first
// bracket: ceil(ln(factor^2)/ln(1 + rel_tol)) + 1.
std::int64_t uniform_grid_jobs(const FcSearchOptions& options);

}  // namespace jamflow::analysis
