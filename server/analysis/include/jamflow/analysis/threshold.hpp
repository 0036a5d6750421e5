// Threshold rules of the paper: f_c from Q(f) and phi_c from P(phi0), with their brackets.
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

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

}  // namespace jamflow::analysis
