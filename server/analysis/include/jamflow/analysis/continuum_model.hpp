// The continuum model of section IV (mu(I) rheology between plates) solved numerically, and
// its small-eps asymptotics. Part of jamflow_analysis (see analysis.hpp for units).
//
// The steady one-dimensional problem for a body force f per mass along x, plates at z = +-H/2:
// - momentum balance d sigma/dz = -rho_s phi(z) f (Eq:x), dp/dz = 0 (Eq:z), so p(z) = P_b and
//   sigma(z) = -rho_s f int_0^z phi (Eq:taud, with sigma(-z) = -sigma(z), Eq:tausym);
// - mu(z) = |sigma|/p (Def:mu); plug (shear rate 0) where mu <= mu_s (Eq:I);
// - elsewhere I = I_0 (mu - mu_s)/(mu_2 - mu) (Eq:mcI), shear rate = I sqrt(p/rho_s)/d (Def:I);
// - u(+-H/2) = 0 (Eq:BC), u(z) = int_|z|^{H/2} shear rate; Q = int rho_s phi u dz (Def:Q);
// - quasi-static pressure Pi(phi) = B (phi - phi_c) (Lim:Pi, taken linear for all phi > phi_c).
//
// phi(z): with `dilatancy` = 0 (the default) phi(z) = phi0 everywhere, which is the paper's
// lowest order (Eq:phie) and exact for f <= f_c. With dilatancy b > 0 the appendix's version is
// solved (Eq:zeta to C:FG) with the closure P(shear rate, phi) that makes the local packing
// phi = Pi^-1(p) - b I, i.e. Delta(phi, shear rate) = 0 (C:FG) reads
// phi_S (1 - F(zeta)) = phi_S - b I(zeta): the plug has phi_S with P_b = Pi(phi_S) (C:P), the
// sheared layer is dilated by b I, and phi_S is found so that the mean packing is phi0
// (Eq:phi, Eq:PhiS). The paper leaves Delta unspecified; this linear phi(I) law is an
// assumption of jamflow (docs/continuum.md).
//
// Signs: the solver gives shear rate = mu_s I_0 sqrt(Pi/rho_s)/((mu_2 - mu_s) d) eps zeta to
// first order, i.e. (mu_2 - mu_s) as in the appendix's Gamma^(1), and a positive U_M; the
// (mu_s - mu_2) of Eq:dg, Eq:umax, Eq:umaxe and alpha is a sign slip of the paper (they would
// make U_M and Q negative for mu_2 > mu_s). The asymptotic functions here use (mu_2 - mu_s).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

struct ContinuumParams {
  double mu_s = 0.0;       // static yield coefficient, (0, 10]
  double mu_2 = 0.0;       // limiting friction, (mu_s, 10]
  double I_0 = 0.0;        // (0, 1000]
  double B = 0.0;          // Pi(phi) = B (phi - phi_c), (0, 1e6]
  double phi_c = 0.0;      // (0, 1)
  double rho_s = k_rho_s;  // solid density, (0, 1000]; 4/pi for m0 = d0 = 1
  double d = 1.2;          // mean diameter in I, (0, 1000]; (1 + s)/2 with s = 1.4
  double dilatancy = 0.0;  // b in phi = Pi^-1(p) - b I, [0, 10]; 0 = uniform phi
};

struct ContinuumChannel {
  double phi0 = 0.0;  // mean packing fraction, (phi_c, 1)
  double H = 0.0;     // plate distance, (0, 1e6]
  // Pi(phi0) when measured; otherwise B (phi0 - phi_c). With it, Pi(phi) = Pi + B (phi - phi0).
  std::optional<double> Pi;
};

// Throw std::invalid_argument naming the field and its allowed range. f in [0, 10].
void validate(const ContinuumParams& params);
void validate(const ContinuumChannel& channel, const ContinuumParams& params);
void validate_force(double f);

// Pi(phi0) of the channel (its measured value, or B (phi0 - phi_c)).
double channel_pressure(const ContinuumParams& params, const ContinuumChannel& channel);

// f_c: the force at which the static plug first yields at the plates, found numerically as the
// root of mu(H/2; f) = mu_s with the static state phi = phi0, p = Pi(phi0) (phi0, P0) and the
// stress integral Eq:taud; equals Eq:fc, 2 mu_s Pi(phi0)/(rho_s phi0 H), to rounding.
double continuum_critical_force(const ContinuumParams& params, const ContinuumChannel& channel);

// The steady solution for one force. ok is false (reason says why, and what f would be
// allowed) when no steady flow exists: mu reaches mu_2 inside the channel (the shear rate of
// Eq:mcI diverges; for uniform phi that is f >= f_c mu_2/mu_s), or the dilated packing would
// be <= 0. For f <= f_c the solution is the jammed state: u = 0, Q = 0, plug_half_width = H/2.
struct ContinuumSolution {
  bool ok = false;
  std::string reason;
  bool flowing = false;
  double f = 0.0, f_c = 0.0, eps = 0.0;  // eps = (f - f_c)/f_c (Def:ep)
  double P_b = 0.0;                      // plate pressure (Eq:pd)
  double phi_S = 0.0;                    // plug packing (Eq:Phi)
  double plug_half_width = 0.0;          // H/2 - l
  double fluid_width = 0.0;              // l, each side
  double mu_plate = 0.0;                 // mu at z = +-H/2
  double U_M = 0.0;                      // u(0)
  double Q = 0.0;                        // Def:Q
  double mean_phi = 0.0;                 // int phi dz/H, phi0 up to the solver's tolerance
  // Profiles on z from -H/2 to H/2 (increasing; the plug sampled coarsely, each sheared layer
  // finely): u, sigma, mu, phi, shear rate.
  std::vector<double> z, u, sigma, mu, phi, shear_rate;
};
// layer_steps: RK4 steps across each sheared layer (even, >= 10); profiles false leaves the
// profile vectors empty (for fits that need Q only).
struct ContinuumSolveOptions {
  int layer_steps = 1000;
  bool profiles = true;
};
ContinuumSolution solve_continuum(const ContinuumParams& params, const ContinuumChannel& channel, double f,
                                  const ContinuumSolveOptions& options = {});

// mu(I): the inverse of Eq:mcI, (mu_s I_0 + mu_2 I)/(I_0 + I), for I >= 0.
double friction_of_inertial_number(const ContinuumParams& params, double I);
// Eq:mcI for mu_s < mu < mu_2, 0 for mu <= mu_s; +inf for mu >= mu_2.
double inertial_number_of_friction(const ContinuumParams& params, double mu);

// The paper's leading order for eps = (f - f_c)/f_c > 0 (signs corrected, see above):
// l = H eps/2 (Eq:le), U_M = U~_M eps^2 with U~_M = mu_s I_0 sqrt(Pi/rho_s) H/(4 (mu_2 - mu_s) d)
// (Eq:umaxe), u = U_M (1 - zeta^2) in the sheared layers (Eq:ue), Q = rho_s phi0 H U_M
// (Eq:Qe, App:Q); alpha = mu_s I_0 phi0 sqrt(rho_s B)/(4 (mu_2 - mu_s) d) and
// beta = rho_s phi0/(2 mu_s B) of Q(x) = alpha (beta x - 1)^2 (after Eq:scaling, f0 = d0 = Q0 = 1).
struct ContinuumAsymptotics {
  double f_c = 0.0, eps = 0.0;
  double fluid_width = 0.0;  // l
  double U_M = 0.0;
  double Q = 0.0;
  double alpha = 0.0, beta = 0.0;
};
ContinuumAsymptotics continuum_asymptotics(const ContinuumParams& params, const ContinuumChannel& channel, double f);
// Eq:ue at one z: U_M in the plug |z| <= H/2 - l, U_M (1 - zeta^2) in the sheared layers, 0 at
// and beyond the plates.
double asymptotic_velocity(const ContinuumAsymptotics& a, double H, double z);

}  // namespace jamflow::analysis
