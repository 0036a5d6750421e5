// Observables and profile binning.
#include "jamflow/observables.hpp"

#include <algorithm>
#include <cmath>

namespace jamflow {

double mass_flux(const State& state) {
  double momentum = 0.0;
  for (std::size_t i = 0; i < state.size(); ++i) momentum += state.mass[i] * state.vx[i];
  return momentum / state.channel.L;
}

double kinetic_energy(const State& state) {
  double energy = 0.0;
  for (std::size_t i = 0; i < state.size(); ++i) {
    energy += state.mass[i] * (state.vx[i] * state.vx[i] + state.vz[i] * state.vz[i]);
  }
  return 0.5 * energy;
}

double max_speed(const State& state) {
  // The maximum and whether any |v|^2 is NaN, each exact in any order, so the loop vectorises
  // (a NaN speed is returned as NaN, which the stability check fails on).
  const double* vx = state.vx.data();
  const double* vz = state.vz.data();
  double max_sq = 0.0;
  int not_a_number = 0;
#pragma omp simd reduction(max : max_sq) reduction(| : not_a_number)
  for (std::size_t i = 0; i < state.size(); ++i) {
    const double sq = vx[i] * vx[i] + vz[i] * vz[i];
    max_sq = sq > max_sq ? sq : max_sq;
    not_a_number |= static_cast<int>(sq != sq);
  }
  return not_a_number != 0 ? std::nan("") : std::sqrt(max_sq);
}

double plate_pressure(const PlateTally& tally, double L) {
  // The force on a plate is minus the force of that plate on the mobile disks.
  return (-tally.top_fz + tally.bottom_fz) / (2.0 * L);
}

void ProfileSums::resize(std::size_t bins) {
  for (auto* column : {&mass, &momentum_x, &area, &kinetic_xz, &kinetic_zz, &contact_xz, &contact_zz}) {
    column->assign(bins, 0.0);
  }
  virial = 0.0;
  samples = 0;
  profile_samples = 0;
}

void ProfileSums::add(const ProfileSums& other) {
  auto add_column = [](std::vector<double>& to, const std::vector<double>& from) {
    for (std::size_t b = 0; b < to.size(); ++b) to[b] += from[b];
  };
  add_column(mass, other.mass);
  add_column(momentum_x, other.momentum_x);
  add_column(area, other.area);
  add_column(kinetic_xz, other.kinetic_xz);
  add_column(kinetic_zz, other.kinetic_zz);
  add_column(contact_xz, other.contact_xz);
  add_column(contact_zz, other.contact_zz);
  virial += other.virial;
  samples += other.samples;
  profile_samples += other.profile_samples;
}

std::size_t ProfileBinning::bin_of(double z) const {
  const double position = (z - m_low) * m_per_width;
  if (!(position > 0.0)) return 0;
  return std::min(m_bins - 1, static_cast<std::size_t>(position));
}

namespace {
// Area of a disk of radius r centred at 0 below height t: integral of 2 sqrt(r^2 - s^2) ds.
double disk_area_below(double t, double r) {
  if (t <= -r) return 0.0;
  if (t >= r) return std::acos(-1.0) * r * r;
  return t * std::sqrt(r * r - t * t) + r * r * std::asin(t / r) + 0.5 * std::acos(-1.0) * r * r;
}
}  // namespace

void ProfileBinning::add_particles(const State& state, ProfileSums& sums) const {
  // Plain pointers: the sums' stores cannot then be taken to change the state's columns.
  const double* z = state.z.data();
  const double* vx = state.vx.data();
  const double* vz = state.vz.data();
  const double* mass = state.mass.data();
  const double* radius = state.radius.data();
  double* mass_sum = sums.mass.data();
  double* momentum_sum = sums.momentum_x.data();
  double* kinetic_xz_sum = sums.kinetic_xz.data();
  double* kinetic_zz_sum = sums.kinetic_zz.data();
  double* area_sum = sums.area.data();
  for (std::size_t i = 0; i < state.size(); ++i) {
    const double zi = z[i];
    const double m = mass[i];
    const std::size_t bin = bin_of(zi);
    mass_sum[bin] += m;
    momentum_sum[bin] += m * vx[i];
    kinetic_xz_sum[bin] += m * vx[i] * vz[i];
    kinetic_zz_sum[bin] += m * vz[i] * vz[i];
    // The area inside bin b is A(t_b+1) - A(t_b), t_b the bin's lower edge relative to the
    // centre: each edge's A once, shared by the two bins it separates.
    const double r = radius[i];
    const std::size_t first = bin_of(zi - r);
    const std::size_t last = bin_of(zi + r);
    double below = disk_area_below(m_low + static_cast<double>(first) * m_width - zi, r);
    for (std::size_t b = first; b <= last; ++b) {
      const double above = disk_area_below(m_low + static_cast<double>(b + 1) * m_width - zi, r);
      area_sum[b] += above - below;
      below = above;
    }
  }
}

void ProfileBinning::add_contact(double z_from, double z_to, double pi_xz, double pi_zz, ProfileSums& sums) const {
  const double lo = z_from < z_to ? z_from : z_to;
  const double hi = z_from < z_to ? z_to : z_from;
  const double span = hi - lo;
  const std::size_t first = bin_of(lo);
  const std::size_t last = bin_of(hi);
  if (first == last || span <= 0.0) {
    sums.contact_xz[first] += pi_xz;
    sums.contact_zz[first] += pi_zz;
    return;
  }
  const double per_length = 1.0 / span;
  for (std::size_t b = first; b <= last; ++b) {
    const double bin_lo = m_low + static_cast<double>(b) * m_width;
    const double inside = std::min(hi, bin_lo + m_width) - std::max(lo, bin_lo);
    // Parts of the segment beyond the outermost bins are folded into them.
    double weight = inside * per_length;
    if (b == first && lo < m_low) weight += (m_low - lo) * per_length;
    if (b == last && hi > m_low + m_bins * m_width) weight += (hi - (m_low + m_bins * m_width)) * per_length;
    sums.contact_xz[b] += weight * pi_xz;
    sums.contact_zz[b] += weight * pi_zz;
  }
}

}  // namespace jamflow
