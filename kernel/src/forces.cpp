// The force loop: pair forces over the half list (parallel, vectorised), summed per disk over
// the full list; and energies over the contacts.
#include "jamflow/forces.hpp"

#include <algorithm>

#include <omp.h>

namespace jamflow {

PlateTally compute_contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                  double body_force) {
  const std::size_t n = state.size();
  const double* x = state.x.data();
  const double* z = state.z.data();
  const double* vx = state.vx.data();
  const double* vz = state.vz.data();
  const double* radius = state.radius.data();
  const double* mass = state.mass.data();
  double* fx = state.fx.data();
  double* fz = state.fz.data();
  const std::uint32_t* row_start = list.row_start().data();
  const std::uint32_t* entry_of_first = list.entry_of_first().data();
  const std::uint32_t* entry_of_second = list.entry_of_second().data();
  const std::size_t entries = list.neighbors().size();
  const std::uint32_t* first = list.half_first().data();
  const std::uint32_t* second = list.half_second().data();
  const std::size_t pairs = list.half_first().size();
  const double L = state.channel.L;
  const double half_L = 0.5 * L;
  const double k = law.k;
  const double eta = law.eta;
  const int threads = list.threads();
  // The force of each full-list entry on its row's disk: a pair's force F is stored at its
  // first disk's entry and -F (exactly) at its second's. Owned by the calling thread, so that
  // simulations on different threads never share it.
  static thread_local std::vector<double> scratch_x, scratch_z;
  if (scratch_x.size() < entries) {
    scratch_x.resize(entries + entries / 4);
    scratch_z.resize(entries + entries / 4);
  }
  double* pair_fx = scratch_x.data();
  double* pair_fz = scratch_z.data();
  double max_overlap_fraction = 0.0;

#pragma omp parallel num_threads(threads) if (threads > 1)
  {
    // Each pair once (the half list), vectorised: no dependence between pairs, and pairs that
    // do not touch give exactly 0 through selects, not branches.
#pragma omp for simd schedule(simd : static) reduction(max : max_overlap_fraction)
    for (std::size_t p = 0; p < pairs; ++p) {
      const std::uint32_t i = first[p];
      const std::uint32_t j = second[p];
      double dx = x[i] - x[j];
      dx = dx > half_L ? dx - L : (dx < -half_L ? dx + L : dx);
      const double dz = z[i] - z[j];
      const double rsq = dx * dx + dz * dz;
      const double contact = radius[i] + radius[j];
      const bool touching = rsq < contact * contact && rsq > 0.0;
      const double r = std::sqrt(touching ? rsq : contact * contact);
      const double inv_r = 1.0 / r;
      const double nx = dx * inv_r;
      const double nz = dz * inv_r;
      const double normal_velocity = (vx[i] - vx[j]) * nx + (vz[i] - vz[j]) * nz;
      const double magnitude = -(k * (r - contact) + eta * normal_velocity);
      const double force_x = touching ? magnitude * nx : 0.0;
      const double force_z = touching ? magnitude * nz : 0.0;
      pair_fx[entry_of_first[p]] = force_x;
      pair_fz[entry_of_first[p]] = force_z;
      pair_fx[entry_of_second[p]] = -force_x;
      pair_fz[entry_of_second[p]] = -force_z;
      const double fraction = touching ? (contact - r) / contact : 0.0;
      max_overlap_fraction = max_overlap_fraction > fraction ? max_overlap_fraction : fraction;
    }
    // Each disk sums the body force and then its row of the full list, in list order, so no
    // thread writes another's disks and the sums do not depend on the thread count.
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      double sum_x = mass[i] * body_force;
      double sum_z = 0.0;
      for (std::uint32_t e = row_start[i]; e < row_start[i + 1]; ++e) {
        sum_x += pair_fx[e];
        sum_z += pair_fz[e];
      }
      fx[i] = sum_x;
      fz[i] = sum_z;
    }
  }

  // Plate contacts, on one thread: few disks, and the plate tallies are sums in a fixed order.
  PlateTally tally;
  const double half_height = state.channel.half_height();
  for (const std::uint32_t i : list.near_plates()) {
    const double xi = x[i];
    const double contact = radius[i] + 0.5 * k_plate_diameter;
    const bool top = z[i] > 0.0;
    const double dz = top ? z[i] - half_height : z[i] + half_height;
    if (std::abs(dz) >= contact) continue;
    const long first_plate = static_cast<long>(std::ceil(xi - contact));
    const long last_plate = static_cast<long>(std::floor(xi + contact));
    for (long plate = first_plate; plate <= last_plate; ++plate) {
      const double dx = xi - static_cast<double>(plate);
      const double rsq = dx * dx + dz * dz;
      if (!(rsq < contact * contact && rsq > 0.0)) continue;
      const double r = std::sqrt(rsq);
      const double nx = dx / r;
      const double nz = dz / r;
      const double normal_velocity = vx[i] * nx + vz[i] * nz;  // plates never move
      const double magnitude = law.normal_force(r - contact, normal_velocity);
      const double force_x = magnitude * nx;
      const double force_z = magnitude * nz;
      fx[i] += force_x;
      fz[i] += force_z;
      if (top) {
        tally.top_fx += force_x;
        tally.top_fz += force_z;
      } else {
        tally.bottom_fx += force_x;
        tally.bottom_fz += force_z;
      }
      max_overlap_fraction = std::max(max_overlap_fraction, (contact - r) / contact);
    }
  }
  tally.max_overlap_fraction = max_overlap_fraction;
  return tally;
}

double elastic_energy(const State& state, const VerletList& list, const LinearSpringDashpot& law) {
  double energy = 0.0;
  for_each_contact(
      state, list,
      [&](std::uint32_t, std::uint32_t, double, double, double r, double contact) { energy += law.energy(r - contact); },
      [&](std::uint32_t, long, bool, double, double, double r, double contact) { energy += law.energy(r - contact); });
  return energy;
}

}  // namespace jamflow
