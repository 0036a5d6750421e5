// The force pass: the arrays of the state and the list handed to the step kernels of the path
// in use (step_kernels.cpp: pair forces over the half list, summed per disk over its slots),
// the plate tallies; and energies over the contacts.
#include "jamflow/forces.hpp"

#include <algorithm>

#include "step_kernels.hpp"

namespace jamflow {

namespace {

// The force pass of the path in use (step_kernels.cpp), then the plate tallies summed in list
// order on one thread, so they do not depend on the thread count.
PlateTally contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law, double body_force,
                          double dt, bool kick, bool records_packed) {
  // Scratch per calling thread: simulations on different threads never share it.
  static thread_local std::vector<double> plate_received_x, plate_received_z;
  static thread_local std::vector<std::uint8_t> plate_is_top;
  const std::size_t near_count = list.near_plates().size();
  plate_received_x.resize(near_count);
  plate_received_z.resize(near_count);
  plate_is_top.resize(near_count);
  step_kernels::ForceArrays arrays;
  arrays.n = state.size();
  arrays.pairs = list.pairs();
  arrays.chunks = list.chunk_width().size();
  arrays.near_count = near_count;
  arrays.x = state.x.data();
  arrays.z = state.z.data();
  arrays.radius = state.radius.data();
  arrays.mass = state.mass.data();
  arrays.inv_mass = state.inv_mass.data();
  arrays.vx = state.vx.data();
  arrays.vz = state.vz.data();
  arrays.fx = state.fx.data();
  arrays.fz = state.fz.data();
  arrays.pair_first = list.pair_first().data();
  arrays.pair_second = list.pair_second().data();
  arrays.pair_contact = list.pair_contact().data();
  arrays.slot_pair = list.slot_pair().data();
  arrays.chunk_offset = list.chunk_offset().data();
  arrays.chunk_width = list.chunk_width().data();
  arrays.near_plates = list.near_plates().data();
  arrays.chunk_near_begin = list.chunk_near_plates_begin().data();
  arrays.plate_received_x = plate_received_x.data();
  arrays.plate_received_z = plate_received_z.data();
  arrays.plate_is_top = plate_is_top.data();
  arrays.disk_records = step_kernels::disk_record_scratch(state.size());
  arrays.records_packed = records_packed;
  arrays.pair_force_records = list.pair_force_records();
  arrays.L = state.channel.L;
  arrays.half_height = state.channel.half_height();
  arrays.k = law.k;
  arrays.eta = law.eta;
  arrays.body_force = body_force;
  arrays.dt = dt;
  arrays.threads = list.threads();
  const step_kernels::ForceMaxima maxima = step_kernels::active().forces(arrays, kick);
  PlateTally tally;
  for (std::size_t k = 0; k < near_count; ++k) {
    if (plate_is_top[k]) {
      tally.top_fx += plate_received_x[k];
      tally.top_fz += plate_received_z[k];
    } else {
      tally.bottom_fx += plate_received_x[k];
      tally.bottom_fz += plate_received_z[k];
    }
  }
  // The pairs' largest (c - r) / r gives the largest overlap fraction (c - r) / c = g / (1 + g),
  // a monotone function of g = (c - r) / r: the pair loop needs no second division.
  const double g = maxima.pair_overlap_per_distance;
  tally.max_overlap_fraction = std::max(g / (1.0 + g), maxima.plate_overlap_fraction);
  return tally;
}

}  // namespace

namespace step_kernels {
double* disk_record_scratch(std::size_t n) {
  // One 32-byte record (x, z, vx, vz) per disk, for the paths that read the pair loop's inputs
  // that way; per calling thread, so simulations on different threads never share it.
  struct alignas(32) DiskRecord {
    double values[4];
  };
  static thread_local std::vector<DiskRecord> records;
  if (records.size() < n) records.resize(n);
  return records.empty() ? nullptr : records.data()->values;
}
}  // namespace step_kernels

PlateTally compute_contact_forces(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                  double body_force) {
  return contact_forces(state, list, law, body_force, 0.0, false, false);
}

PlateTally compute_forces_and_kick(State& state, const VerletList& list, const LinearSpringDashpot& law,
                                   double body_force, double dt, bool records_packed) {
  return contact_forces(state, list, law, body_force, dt, true, records_packed);
}

double elastic_energy(const State& state, const VerletList& list, const LinearSpringDashpot& law) {
  double energy = 0.0;
  for_each_contact(
      state, list,
      [&](std::uint32_t, std::uint32_t, double, double, double r, double contact) {
        energy += law.energy(r - contact);
      },
      [&](std::uint32_t, long, bool, double, double, double r, double contact) { energy += law.energy(r - contact); });
  return energy;
}

}  // namespace jamflow
