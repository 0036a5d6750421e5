// Force evaluation: the one generic loop over contacts (mobile pairs and mobile-plate pairs).
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "jamflow/contact_law.hpp"
#include "jamflow/neighbor_list.hpp"
#include "jamflow/state.hpp"
#include "jamflow/units.hpp"

namespace jamflow {

// What one force evaluation measured on the plates, summed over both of them.
struct PlateTally {
  double top_fx = 0, top_fz = 0;        // force of the top plate on the mobile disks
  double bottom_fx = 0, bottom_fz = 0;  // force of the bottom plate on the mobile disks
  double max_overlap_fraction = 0;      // largest (d_ij - r_ij) / d_ij over all contacts
};

// An observer sees every contact with the force on disk i (the pair force is +F on i and -F
// on j, or on the plate disk). NoObserver compiles to nothing.
struct NoObserver {
  static constexpr bool k_active = false;
  void pair(std::uint32_t, std::uint32_t, double, double, double, double) {}
  void plate(std::uint32_t, long, bool, double, double, double, double) {}
};

// Calls visit_plate(i, n, top, dx, dz, r, d_ij) for each plate disk n (at x = n, z = +-H/2)
// that disk i overlaps; dx, dz point from the plate disk to i. Plate disks sit at integer x, so
// the ones disk i can touch are found from the lattice itself; the list only narrows the disks
// that are near a plate at all.
template <class PlateVisit>
void for_each_plate_contact(const State& state, const VerletList& list, PlateVisit&& visit_plate) {
  const double half_height = state.channel.half_height();
  for (const std::uint32_t i : list.near_plates()) {
    const double xi = state.x[i];
    const double contact = state.radius[i] + 0.5 * k_plate_diameter;
    const bool top = state.z[i] > 0.0;
    const double dz = top ? state.z[i] - half_height : state.z[i] + half_height;
    if (std::abs(dz) >= contact) continue;
    const long first = static_cast<long>(std::ceil(xi - contact));
    const long last = static_cast<long>(std::floor(xi + contact));
    for (long plate = first; plate <= last; ++plate) {
      const double dx = xi - static_cast<double>(plate);
      const double rsq = dx * dx + dz * dz;
      if (rsq < contact * contact && rsq > 0.0) visit_plate(i, plate, top, dx, dz, std::sqrt(rsq), contact);
    }
  }
}

// Visits every contact: calls visit_pair(i, j, dx, dz, r, d_ij) for listed pairs that overlap
// (dx, dz point from j to i), then for_each_plate_contact. This and the step kernels' force
// pass are the places that decide what touches what (the same test, r < d_ij and r > 0).
template <class PairVisit, class PlateVisit>
void for_each_contact(const State& state, const VerletList& list, PairVisit&& visit_pair, PlateVisit&& visit_plate) {
  const Channel& channel = state.channel;
  const auto& first = list.pair_first();
  const auto& second = list.pair_second();
  for (std::size_t p = 0; p < list.pairs(); ++p) {
    const std::uint32_t i = first[p];
    const std::uint32_t j = second[p];
    const double dx = channel.minimum_image_x(state.x[i] - state.x[j]);
    const double dz = state.z[i] - state.z[j];
    const double rsq = dx * dx + dz * dz;
    const double contact = state.radius[i] + state.radius[j];
    if (rsq < contact * contact && rsq > 0.0) visit_pair(i, j, dx, dz, std::sqrt(rsq), contact);
  }
  for_each_plate_contact(state, list, visit_plate);
}

// Evaluates all forces: contacts by `law` with the velocities currently in `state` (the
// integrator calls this with the half-step velocities v(n+1/2), as LAMMPS's velocity Verlet
// does), plus the body force m_i f along +x. Overwrites state.fx, state.fz. Runs on
// list.threads() threads; each disk sums the body force, then its pair slots in order (see
// VerletList), then its plate contacts, so the result does not depend on the thread count.
PlateTally compute_contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                  double body_force);

// The same, then the second velocity-Verlet half-step v += dt F / 2m of every disk (as
// integrate_step_two, bit for bit) in the same pass over the disks. records_packed: the
// first half-step just wrote the pair loop's disk records for this very state
// (integrate_step_one with pack_records, no rebuild since), so the force pass skips packing
// them; velocity_verlet_step is the only caller that may say so.
PlateTally compute_forces_and_kick(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                   double body_force, double dt, bool records_packed = false);

// The same, and shows every contact once to `observer` (on one thread, after the forces, in
// list order: the pairs, then the plate contacts). A pair's force is the one the force pass
// stored (list.pair_force_records(): the force on the pair's first disk, exactly 0 for a pair
// that does not touch), so the pairs cost the observer no second force evaluation; the plate
// contacts, a few per disk near a plate, are evaluated again by `law`.
template <class Observer = NoObserver>
PlateTally compute_forces(State& state, const VerletList& list, const LinearSpringDashpot& law, double body_force,
                          Observer&& observer = Observer{}) {
  const PlateTally tally = compute_contact_forces(state, list, law, body_force);
  if constexpr (std::decay_t<Observer>::k_active) {
    const double* pair_forces = list.pair_force_records();
    const auto& first = list.pair_first();
    const auto& second = list.pair_second();
    for (std::size_t p = 0; p < list.pairs(); ++p) {
      const double force_x = pair_forces[2 * p];
      const double force_z = pair_forces[2 * p + 1];
      if (force_x == 0.0 && force_z == 0.0) continue;  // not touching (or touching with no force)
      const std::uint32_t i = first[p];
      const std::uint32_t j = second[p];
      const double dx = state.channel.minimum_image_x(state.x[i] - state.x[j]);
      observer.pair(i, j, dx, state.z[i] - state.z[j], force_x, force_z);
    }
    for_each_plate_contact(
        state, list, [&](std::uint32_t i, long plate, bool top, double dx, double dz, double r, double contact) {
          const double nx = dx / r;
          const double nz = dz / r;
          const double magnitude = law.normal_force(r - contact, state.vx[i] * nx + state.vz[i] * nz);
          observer.plate(i, plate, top, dx, dz, magnitude * nx, magnitude * nz);
        });
  }
  return tally;
}

// Elastic energy of all contacts, sum of k u^2 / 2.
double elastic_energy(const State& state, const VerletList& list, const LinearSpringDashpot& law);

}  // namespace jamflow
