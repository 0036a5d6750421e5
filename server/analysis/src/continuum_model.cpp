// The steady 1D continuum problem of section IV solved by quadrature and RK4, and its asymptotics.
#include "jamflow/analysis/continuum_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace jamflow::analysis {

namespace {

// Plug: nodes from z = 0 to its edge in the returned profile (the plug is exact, u = U_M).
constexpr int k_plug_nodes = 40;

std::string text(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

void require(bool ok, const std::string& field, const std::string& range, double value) {
  if (!ok) throw std::invalid_argument(field + " must be in " + range + ", got " + text(value));
}

// One integration of the sheared layer for a trial plug packing phi_S.
struct Layer {
  bool valid = false;
  std::string why;
  double P_b = 0.0, phi_S = 0.0, z_p = 0.0, mean_phi = 0.0;
  std::vector<double> z, mass, w, phi, rate, mu;  // fluid nodes; mass = int_0^z phi, w = int_{z_p}^z rate
};

struct LocalState {
  bool valid = true;
  double mu = 0.0, phi = 0.0, rate = 0.0;
};

LocalState local_state(const ContinuumParams& p, double f, double P_b, double phi_S, double mass) {
  LocalState s;
  s.mu = p.rho_s * f * mass / P_b;  // |sigma|/p with sigma from Eq:taud
  if (!(s.mu < p.mu_2)) {
    s.valid = false;
    return s;
  }
  const double I = inertial_number_of_friction(p, s.mu);
  s.phi = phi_S - p.dilatancy * I;
  if (!(s.phi > 0.0)) {
    s.valid = false;
    return s;
  }
  s.rate = I * std::sqrt(P_b / p.rho_s) / p.d;  // Def:I
  return s;
}

Layer integrate_layer(const ContinuumParams& p, double Pi0, double phi0, double H, double f, double phi_S, int steps) {
  Layer L;
  L.phi_S = phi_S;
  L.P_b = Pi0 + p.B * (phi_S - phi0);  // C:P, Pi linear (Lim:Pi)
  if (!(L.P_b > 0.0)) {
    L.why = "the plug pressure Pi(phi_S) is not positive";
    return L;
  }
  L.z_p = p.mu_s * L.P_b / (p.rho_s * phi_S * f);  // C:lc
  if (L.z_p >= 0.5 * H) {
    L.z_p = 0.5 * H;
    L.valid = true;
    L.mean_phi = phi_S;
    return L;
  }
  const double h = (0.5 * H - L.z_p) / steps;
  double mass = phi_S * L.z_p, w = 0.0;
  auto record = [&](double z, const LocalState& s) {
    L.z.push_back(z);
    L.mass.push_back(mass);
    L.w.push_back(w);
    L.phi.push_back(s.phi);
    L.rate.push_back(s.rate);
    L.mu.push_back(s.mu);
  };
  LocalState s0 = local_state(p, f, L.P_b, phi_S, mass);
  if (!s0.valid) {
    L.why = "mu reaches mu_2 at the plug edge";
    return L;
  }
  record(L.z_p, s0);
  for (int i = 0; i < steps; ++i) {
    // State (mass, w): d mass/dz = phi(mu), dw/dz = shear rate(mu), mu = rho_s f mass/P_b.
    const LocalState k1 = local_state(p, f, L.P_b, phi_S, mass);
    const LocalState k2 = local_state(p, f, L.P_b, phi_S, mass + 0.5 * h * k1.phi);
    const LocalState k3 = local_state(p, f, L.P_b, phi_S, mass + 0.5 * h * k2.phi);
    const LocalState k4 = local_state(p, f, L.P_b, phi_S, mass + h * k3.phi);
    if (!(k1.valid && k2.valid && k3.valid && k4.valid)) {
      L.why = p.dilatancy > 0.0 ? "mu reaches mu_2 (or the dilated packing reaches 0) before the plate"
                                : "mu reaches mu_2 before the plate";
      return L;
    }
    mass += h / 6.0 * (k1.phi + 2.0 * k2.phi + 2.0 * k3.phi + k4.phi);
    w += h / 6.0 * (k1.rate + 2.0 * k2.rate + 2.0 * k3.rate + k4.rate);
    const LocalState s = local_state(p, f, L.P_b, phi_S, mass);
    if (!s.valid) {
      L.why = "mu reaches mu_2 at the plate";
      return L;
    }
    record(L.z_p + (i + 1) * h, s);
  }
  L.valid = true;
  L.mean_phi = 2.0 * mass / H;  // Eq:phi by symmetry
  return L;
}

// Simpson's rule over equally spaced nodes (odd count).
double simpson(const std::vector<double>& y, double h) {
  const std::size_t n = y.size();
  double sum = y.front() + y.back();
  for (std::size_t i = 1; i + 1 < n; ++i) sum += (i % 2 == 1 ? 4.0 : 2.0) * y[i];
  return sum * h / 3.0;
}

void mirror_profiles(ContinuumSolution& s, const std::vector<double>& z, const std::vector<double>& u,
                     const std::vector<double>& sigma, const std::vector<double>& mu, const std::vector<double>& phi,
                     const std::vector<double>& rate) {
  // z >= 0 given from 0 upwards; the negative half mirrors it (u, mu, phi, rate even; sigma odd).
  const std::size_t n = z.size();
  for (std::size_t k = n; k-- > 1;) {
    s.z.push_back(-z[k]);
    s.u.push_back(u[k]);
    s.sigma.push_back(-sigma[k]);
    s.mu.push_back(mu[k]);
    s.phi.push_back(phi[k]);
    s.shear_rate.push_back(rate[k]);
  }
  for (std::size_t k = 0; k < n; ++k) {
    s.z.push_back(z[k]);
    s.u.push_back(u[k]);
    s.sigma.push_back(sigma[k]);
    s.mu.push_back(mu[k]);
    s.phi.push_back(phi[k]);
    s.shear_rate.push_back(rate[k]);
  }
}

}  // namespace

void validate(const ContinuumParams& p) {
  require(p.mu_s > 0.0 && p.mu_s <= 10.0, "mu_s", "(0, 10]", p.mu_s);
  require(p.mu_2 > p.mu_s && p.mu_2 <= 10.0, "mu_2", "(mu_s, 10] = (" + text(p.mu_s) + ", 10]", p.mu_2);
  require(p.I_0 > 0.0 && p.I_0 <= 1000.0, "I_0", "(0, 1000]", p.I_0);
  require(p.B > 0.0 && p.B <= 1e6, "B", "(0, 1e6]", p.B);
  require(p.phi_c > 0.0 && p.phi_c < 1.0, "phi_c", "(0, 1)", p.phi_c);
  require(p.rho_s > 0.0 && p.rho_s <= 1000.0, "rho_s", "(0, 1000]", p.rho_s);
  require(p.d > 0.0 && p.d <= 1000.0, "d", "(0, 1000]", p.d);
  require(p.dilatancy >= 0.0 && p.dilatancy <= 10.0, "dilatancy", "[0, 10]", p.dilatancy);
}

void validate(const ContinuumChannel& c, const ContinuumParams& p) {
  require(c.phi0 > p.phi_c && c.phi0 < 1.0, "phi0", "(phi_c, 1) = (" + text(p.phi_c) + ", 1) (jammed side)", c.phi0);
  require(c.H > 0.0 && c.H <= 1e6, "H", "(0, 1e6]", c.H);
  if (c.Pi) require(*c.Pi > 0.0 && std::isfinite(*c.Pi), "Pi", "(0, inf)", *c.Pi);
}

void validate_force(double f) { require(f >= 0.0 && f <= 10.0, "f", "[0, 10]", f); }

double channel_pressure(const ContinuumParams& p, const ContinuumChannel& c) {
  return c.Pi ? *c.Pi : p.B * (c.phi0 - p.phi_c);
}

double friction_of_inertial_number(const ContinuumParams& p, double I) {
  return (p.mu_s * p.I_0 + p.mu_2 * I) / (p.I_0 + I);
}

double inertial_number_of_friction(const ContinuumParams& p, double mu) {
  if (mu <= p.mu_s) return 0.0;
  if (mu >= p.mu_2) return std::numeric_limits<double>::infinity();
  return p.I_0 * (mu - p.mu_s) / (p.mu_2 - mu);
}

double continuum_critical_force(const ContinuumParams& p, const ContinuumChannel& c) {
  validate(p);
  validate(c, p);
  const double Pi0 = channel_pressure(p, c);
  // Static state: phi = phi0 (phi0), p = Pi(phi0) (P0); mu at the plate from Eq:taud by the
  // trapezoid rule (exact for the uniform packing of the jammed state).
  auto plate_friction = [&](double f) {
    const double half = 0.5 * c.H;
    const double mass = 0.5 * (c.phi0 + c.phi0) * half;
    return p.rho_s * f * mass / Pi0;
  };
  // Bracket the yield force in f, then bisect: the plate yields where mu(H/2) first exceeds mu_s.
  double lo = 0.0, hi = 1.0;
  while (plate_friction(hi) <= p.mu_s) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (plate_friction(mid) <= p.mu_s ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ContinuumSolution solve_continuum(const ContinuumParams& p, const ContinuumChannel& c, double f,
                                  const ContinuumSolveOptions& options) {
  if (options.layer_steps < 10 || options.layer_steps % 2 != 0) {
    throw std::invalid_argument("layer_steps must be even and >= 10, got " + std::to_string(options.layer_steps));
  }
  const int steps = options.layer_steps;
  validate(p);
  validate(c, p);
  validate_force(f);
  ContinuumSolution s;
  const double Pi0 = channel_pressure(p, c);
  const double half = 0.5 * c.H;
  s.f = f;
  s.f_c = continuum_critical_force(p, c);
  s.eps = (f - s.f_c) / s.f_c;

  if (f <= s.f_c) {  // jammed: the static solution of section "Critical force"
    s.ok = true;
    s.P_b = Pi0;
    s.phi_S = c.phi0;
    s.mean_phi = c.phi0;
    s.plug_half_width = half;
    s.mu_plate = p.rho_s * c.phi0 * f * half / Pi0;  // Eq:mu
    std::vector<double> z, zero, sigma, mu, phi;
    for (int k = 0; k <= 2 * k_plug_nodes; ++k) {
      const double zk = half * k / (2.0 * k_plug_nodes);
      z.push_back(zk);
      zero.push_back(0.0);
      sigma.push_back(-p.rho_s * c.phi0 * f * zk);  // Eq:tau
      mu.push_back(p.rho_s * c.phi0 * f * zk / Pi0);
      phi.push_back(c.phi0);
    }
    if (options.profiles) mirror_profiles(s, z, zero, sigma, mu, phi, zero);
    return s;
  }

  Layer layer;
  if (p.dilatancy == 0.0) {
    layer = integrate_layer(p, Pi0, c.phi0, c.H, f, c.phi0, steps);
    if (!layer.valid) {
      s.reason = "no steady flow at f = " + text(f) + ": " + layer.why +
                 " (uniform phi: f must be below f_c mu_2/mu_s = " + text(s.f_c * p.mu_2 / p.mu_s) + ")";
      return s;
    }
  } else {
    // phi_S from Eq:PhiS: the mean packing of the dilated solution equals phi0. Too small a
    // phi_S gives too low a pressure, mu reaches mu_2 (counted as too little mass); a phi_S with
    // the plug filling the channel has mean phi_S > phi0.
    auto excess = [&](const Layer& l) { return l.valid ? l.mean_phi - c.phi0 : -1.0; };
    double lo = c.phi0, hi = c.phi0;
    Layer top;
    bool bracketed = false;
    for (int k = 1; k <= 60 && !bracketed; ++k) {
      hi = c.phi0 + (1.0 - c.phi0) * (1.0 - std::ldexp(1.0, -k));
      top = integrate_layer(p, Pi0, c.phi0, c.H, f, hi, steps);
      if (excess(top) > 0.0)
        bracketed = true;
      else
        lo = hi;
    }
    if (!bracketed) {
      s.reason = "no steady flow at f = " + text(f) + ": no plug packing phi_S < 1 keeps mu below mu_2 with mean phi0";
      return s;
    }
    for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
      const double mid = 0.5 * (lo + hi);
      const Layer trial = integrate_layer(p, Pi0, c.phi0, c.H, f, mid, steps);
      (excess(trial) > 0.0 ? hi : lo) = mid;
    }
    layer = integrate_layer(p, Pi0, c.phi0, c.H, f, hi, steps);
    if (!layer.valid) {
      s.reason = "no steady flow at f = " + text(f) + ": " + layer.why;
      return s;
    }
  }

  s.ok = true;
  s.P_b = layer.P_b;
  s.phi_S = layer.phi_S;
  s.mean_phi = layer.mean_phi;
  s.plug_half_width = layer.z_p;
  s.fluid_width = half - layer.z_p;
  if (layer.z.empty()) {  // the plug fills the channel (only at the bisection's edge)
    s.mu_plate = p.mu_s;
    return s;
  }
  s.flowing = true;
  s.mu_plate = layer.mu.back();
  s.U_M = layer.w.back();
  // z >= 0 half: the plug (u = U_M), then the sheared layer with u = U_M - w (Eq:BC at the plate).
  std::vector<double> z, u, sigma, mu, phi, rate, phi_u;
  for (int k = 0; k < k_plug_nodes; ++k) {
    const double zk = layer.z_p * k / k_plug_nodes;
    z.push_back(zk);
    u.push_back(s.U_M);
    sigma.push_back(-p.rho_s * f * layer.phi_S * zk);
    mu.push_back(p.rho_s * f * layer.phi_S * zk / layer.P_b);
    phi.push_back(layer.phi_S);
    rate.push_back(0.0);
  }
  for (std::size_t i = 0; i < layer.z.size(); ++i) {
    z.push_back(layer.z[i]);
    u.push_back(s.U_M - layer.w[i]);
    sigma.push_back(-p.rho_s * f * layer.mass[i]);
    mu.push_back(layer.mu[i]);
    phi.push_back(layer.phi[i]);
    rate.push_back(layer.rate[i]);
    phi_u.push_back(layer.phi[i] * (s.U_M - layer.w[i]));
  }
  u.back() = 0.0;  // exactly Eq:BC
  phi_u.back() = 0.0;
  // Def:Q: twice the z >= 0 half, the plug exactly and the layer by Simpson's rule.
  const double h = (half - layer.z_p) / options.layer_steps;
  s.Q = 2.0 * p.rho_s * (layer.phi_S * s.U_M * layer.z_p + simpson(phi_u, h));
  if (options.profiles) mirror_profiles(s, z, u, sigma, mu, phi, rate);
  return s;
}

ContinuumAsymptotics continuum_asymptotics(const ContinuumParams& p, const ContinuumChannel& c, double f) {
  validate(p);
  validate(c, p);
  validate_force(f);
  ContinuumAsymptotics a;
  const double Pi0 = channel_pressure(p, c);
  a.f_c = 2.0 * p.mu_s * Pi0 / (p.rho_s * c.phi0 * c.H);  // Eq:fc
  a.eps = (f - a.f_c) / a.f_c;
  a.alpha = p.mu_s * p.I_0 * c.phi0 * std::sqrt(p.rho_s * p.B) / (4.0 * (p.mu_2 - p.mu_s) * p.d);
  a.beta = p.rho_s * c.phi0 / (2.0 * p.mu_s * p.B);
  if (a.eps <= 0.0) return a;
  a.fluid_width = 0.5 * c.H * a.eps;                                                                         // Eq:le
  const double U_tilde = p.mu_s * p.I_0 * std::sqrt(Pi0 / p.rho_s) * c.H / (4.0 * (p.mu_2 - p.mu_s) * p.d);  // Eq:umaxe
  a.U_M = U_tilde * a.eps * a.eps;
  a.Q = p.rho_s * c.phi0 * c.H * a.U_M;  // Eq:Qe
  return a;
}

double asymptotic_velocity(const ContinuumAsymptotics& a, double H, double z) {
  const double az = std::abs(z);
  if (az >= 0.5 * H) return 0.0;
  if (a.fluid_width <= 0.0 || az <= 0.5 * H - a.fluid_width) return a.U_M;
  const double zeta = (az - 0.5 * H + a.fluid_width) / a.fluid_width;  // Eq:zeta
  return a.U_M * std::abs(1.0 - zeta * zeta);                          // Eq:ue
}

}  // namespace jamflow::analysis
