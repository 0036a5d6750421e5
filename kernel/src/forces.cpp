// The force loop: pair forces over the half list (parallel, vectorised), summed per disk over
// its slots; and energies over the contacts.
#include "jamflow/forces.hpp"

#include <algorithm>
#include <cstring>

#include <omp.h>

namespace jamflow {

namespace {

// The 8 lanes of a slot chunk as one vector (GCC/Clang vector extension: one AVX-512 register,
// or two or four narrower ones, whatever the target has).
constexpr std::size_t k_lanes = VerletList::k_chunk;
using Lanes = double __attribute__((vector_size(k_lanes * sizeof(double))));

Lanes load_lanes(const double* from) {
  Lanes lanes;
  std::memcpy(&lanes, from, sizeof(lanes));
  return lanes;
}

// The force loop; with kick, also the second velocity-Verlet half-step v += dt F / 2m of every
// disk as soon as its force is complete (the disks near a plate after their plate contacts,
// which see the half-step velocities), with integrate_step_two's arithmetic.
template <bool kick>
PlateTally contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law, double body_force,
                          double dt) {
  const std::size_t n = state.size();
  const double* x = state.x.data();
  const double* z = state.z.data();
  double* vx = state.vx.data();
  double* vz = state.vz.data();
  const double* inv_mass = state.inv_mass.data();
  const double half_dt = 0.5 * dt;
  const std::uint8_t* plate_lanes = list.chunk_plate_lanes().data();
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
  constexpr std::size_t lanes = k_lanes;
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
      const double overlap_per_distance = touching ? (contact - r) * inv_r : 0.0;
      max_overlap_fraction = max_overlap_fraction > overlap_per_distance ? max_overlap_fraction : overlap_per_distance;
    }
    // Each chunk of 8 disks sums the body force and then its slots in order, 8 lanes at a
    // time, so no thread writes another's disks and the sums do not depend on the thread count.
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t base = c * lanes;
      const std::size_t valid = std::min(lanes, n - base);
      Lanes sum_x{}, sum_z{};
      for (std::size_t l = 0; l < valid; ++l) sum_x[l] = mass[base + l] * body_force;
      const double* slot_x = pair_fx + chunk_offset[c];
      const double* slot_z = pair_fz + chunk_offset[c];
      for (std::uint32_t s = 0; s < chunk_width[c]; ++s, slot_x += lanes, slot_z += lanes) {
        sum_x += load_lanes(slot_x);
        sum_z += load_lanes(slot_z);
      }
      for (std::size_t l = 0; l < valid; ++l) {
        fx[base + l] = sum_x[l];
        fz[base + l] = sum_z[l];
      }
      if constexpr (kick) {
        for (std::size_t l = 0; l < valid; ++l) {
          if ((plate_lanes[c] >> l) & 1u) continue;
          vx[base + l] += half_dt * fx[base + l] * inv_mass[base + l];
          vz[base + l] += half_dt * fz[base + l] * inv_mass[base + l];
        }
      }
    }
  }
  // The pairs' largest (c - r) / r gives the largest overlap fraction (c - r) / c = g / (1 + g),
  // a monotone function of g = (c - r) / r: the loop needs no second division.
  max_overlap_fraction = max_overlap_fraction / (1.0 + max_overlap_fraction);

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
  if constexpr (kick) {
    for (const std::uint32_t i : list.near_plates()) {
      vx[i] += half_dt * fx[i] * inv_mass[i];
      vz[i] += half_dt * fz[i] * inv_mass[i];
    }
  }
  tally.max_overlap_fraction = max_overlap_fraction;
  return tally;
}

}  // namespace

PlateTally compute_contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                  double body_force) {
  return contact_forces<false>(state, list, law, body_force, 0.0);
}

PlateTally compute_forces_and_kick(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                   double body_force, double dt) {
  return contact_forces<true>(state, list, law, body_force, dt);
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
