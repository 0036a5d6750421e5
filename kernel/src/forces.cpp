// The force loop: pair forces over the half list (parallel, vectorised), summed per disk over
// its slots; and energies over the contacts.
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
  const std::uint32_t* slot_first = list.slot_first().data();
  const std::uint32_t* slot_second = list.slot_second().data();
  const std::uint32_t* first = list.pair_first().data();
  const std::uint32_t* second = list.pair_second().data();
  const std::uint32_t* chunk_offset = list.chunk_offset().data();
  const std::uint32_t* chunk_width = list.chunk_width().data();
  const std::size_t pairs = list.pairs();
  const std::size_t chunks = list.chunk_width().size();
  constexpr std::size_t lanes = VerletList::k_chunk;
  const double L = state.channel.L;
  const double half_L = 0.5 * L;
  const double k = law.k;
  const double eta = law.eta;
  const int threads = list.threads();
  // The force of each pair on its first disk goes to that disk's slot, exactly its negative to
  // the second disk's slot; the padding slots stay 0.
  double* pair_fx = list.pair_force_x();
  double* pair_fz = list.pair_force_z();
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
      pair_fx[slot_first[p]] = force_x;
      pair_fz[slot_first[p]] = force_z;
      pair_fx[slot_second[p]] = -force_x;
      pair_fz[slot_second[p]] = -force_z;
      const double fraction = touching ? (contact - r) / contact : 0.0;
      max_overlap_fraction = max_overlap_fraction > fraction ? max_overlap_fraction : fraction;
    }
    // Each chunk of 8 disks sums the body force and then its slots in order, 8 lanes at a
    // time, so no thread writes another's disks and the sums do not depend on the thread count.
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t base = c * lanes;
      const std::size_t valid = std::min(lanes, n - base);
      double sum_x[lanes], sum_z[lanes];
      for (std::size_t l = 0; l < lanes; ++l) {
        sum_x[l] = l < valid ? mass[base + l] * body_force : 0.0;
        sum_z[l] = 0.0;
      }
      const double* slot_x = pair_fx + chunk_offset[c];
      const double* slot_z = pair_fz + chunk_offset[c];
      for (std::uint32_t s = 0; s < chunk_width[c]; ++s, slot_x += lanes, slot_z += lanes) {
#pragma omp simd
        for (std::size_t l = 0; l < lanes; ++l) {
          sum_x[l] += slot_x[l];
          sum_z[l] += slot_z[l];
        }
      }
      for (std::size_t l = 0; l < valid; ++l) {
        fx[base + l] = sum_x[l];
        fz[base + l] = sum_z[l];
      }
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
