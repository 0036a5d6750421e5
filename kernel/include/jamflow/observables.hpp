// Observables: free functions of the state, and the accumulators of z-profiles.
#pragma once

#include <cstdint>
#include <vector>

#include "jamflow/forces.hpp"

namespace jamflow {

// Mass flux Q = sum_i m_i v_ix / L (paper, section "Flow near jamming").
double mass_flux(const State& state);
// Kinetic energy sum_i m_i |v_i|^2 / 2.
double kinetic_energy(const State& state);
// Largest |v_i|.
double max_speed(const State& state);

// Normal force per length on the plates, both plates averaged: (F_top,z - F_bottom,z) / 2L
// with F the force the mobile disks exert on each plate.
double plate_pressure(const PlateTally& tally, double L);

// Binned z-profiles summed over samples. Stresses follow Irving-Kirkwood: a contact's
// r_ij F_ij is spread along the segment between the two centres in proportion to the length
// of it inside each bin (so the momentum balance holds bin by bin); kinetic parts are binned
// at the disk centre; the area fraction uses the exact area of each disk inside each bin.
//
// Signs: `contact_xz` and `kinetic_xz` sum the pressure tensor Pi_xz = sum r_x F_z (and
// m v_x v_z), compression positive; the reported sigma_xz = -Pi_xz is the paper's sigma(z),
// which obeys d sigma / dz = -rho_s phi f (Eq:x); the reported sigma_zz = Pi_zz is the paper's
// normal stress p(z), uniform in z in a steady state (Eq:z).
//
// A chunk of the production spans `samples` raw samples (one per unit of simulated time); the
// profiles and the virial are summed over `profile_samples` of them (every
// Scene::profile_every-th), the divisor of their window means.
struct ProfileSums {
  std::vector<double> mass, momentum_x, area;
  std::vector<double> kinetic_xz, kinetic_zz, contact_xz, contact_zz;
  double virial = 0.0;  // sum over the profile samples of StressObserver::virial
  std::int64_t samples = 0;
  std::int64_t profile_samples = 0;

  void resize(std::size_t bins);
  void add(const ProfileSums& other);
  std::size_t bins() const { return mass.size(); }
};

class ProfileBinning {
 public:
  ProfileBinning(double H, std::size_t bins)
      : m_low(-0.5 * H), m_width(H / static_cast<double>(bins)), m_per_width(1.0 / m_width), m_bins(bins) {}
  std::size_t bins() const { return m_bins; }
  double width() const { return m_width; }
  double centre(std::size_t bin) const { return m_low + (static_cast<double>(bin) + 0.5) * m_width; }
  std::size_t bin_of(double z) const;

  // Adds the disk-centred parts (mass, momentum, exact area, kinetic stress) of one sample.
  void add_particles(const State& state, ProfileSums& sums) const;
  // Spreads one contact's r_a F_b over the bins between z_from and z_to.
  void add_contact(double z_from, double z_to, double pi_xz, double pi_zz, ProfileSums& sums) const;

 private:
  double m_low, m_width, m_per_width;
  std::size_t m_bins;
};

// Observer for compute_forces that records a sample's contact stresses and virial.
struct StressObserver {
  static constexpr bool k_active = true;
  const State* state;
  const ProfileBinning* binning;
  ProfileSums* sums;
  double virial = 0.0;  // sum over contacts, plate contacts included, of r_ij . F_ij

  void pair(std::uint32_t i, std::uint32_t, double dx, double dz, double force_x, double force_z) {
    virial += dx * force_x + dz * force_z;
    binning->add_contact(state->z[i], state->z[i] - dz, dx * force_z, dz * force_z, *sums);
  }
  void plate(std::uint32_t i, long, bool, double dx, double dz, double force_x, double force_z) {
    virial += dx * force_x + dz * force_z;
    binning->add_contact(state->z[i], state->z[i] - dz, dx * force_z, dz * force_z, *sums);
  }
};

// Paper, Appendix A: P = sum_i sum_{j>i} r_ij . F_ij / (2 L H), the plate disks counted as
// the j of their contacts (so that a static packing's P equals the plate pressure when the
// stress is isotropic).
inline double virial_pressure(double virial, double L, double H) { return virial / (2.0 * L * H); }

}  // namespace jamflow
