// The force loop over the full list (parallel, vectorised), and energies over the contacts.
#include "jamflow/forces.hpp"

#include <algorithm>

#include <omp.h>

namespace jamflow {

namespace {

// Disks per chunk of the pair loop: the chunk's pair forces stay in the L1 cache between
// the vectorised evaluation and the per-disk sums.
constexpr std::size_t k_chunk = 256;

struct ChunkScratch {
  std::vector<double> fx, fz;
};

}  // namespace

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
  const std::uint32_t* neighbors = list.neighbors().data();
  const std::uint32_t* owners = list.owners().data();
  const double L = state.channel.L;
  const double half_L = 0.5 * L;
  const double k = law.k;
  const double eta = law.eta;
  const int threads = list.threads();
  const std::size_t chunks = (n + k_chunk - 1) / k_chunk;
  double max_overlap_fraction = 0.0;

#pragma omp parallel num_threads(threads) if (threads > 1) reduction(max : max_overlap_fraction)
  {
    static thread_local ChunkScratch scratch;
#pragma omp for schedule(static)
    for (std::size_t chunk = 0; chunk < chunks; ++chunk) {
      const std::size_t begin = chunk * k_chunk;
      const std::size_t end = std::min(n, begin + k_chunk);
      const std::uint32_t first = row_start[begin];
      const std::uint32_t last = row_start[end];
      const std::size_t entries = last - first;
      if (scratch.fx.size() < entries) {
        scratch.fx.resize(2 * entries);
        scratch.fz.resize(2 * entries);
      }
      double* pair_fx = scratch.fx.data();
      double* pair_fz = scratch.fz.data();
      // Pair forces on the row's disk, one per list entry: no dependence between entries, so
      // the compiler vectorises it; non-touching entries give exactly 0 (selects, no branch).
      double chunk_max = 0.0;
#pragma omp simd reduction(max : chunk_max)
      for (std::size_t e = 0; e < entries; ++e) {
        const std::uint32_t i = owners[first + e];
        const std::uint32_t j = neighbors[first + e];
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
        pair_fx[e] = touching ? magnitude * nx : 0.0;
        pair_fz[e] = touching ? magnitude * nz : 0.0;
        const double fraction = touching ? (contact - r) / contact : 0.0;
        chunk_max = chunk_max > fraction ? chunk_max : fraction;
      }
      max_overlap_fraction = std::max(max_overlap_fraction, chunk_max);
      // Each disk's sum, in list order.
      for (std::size_t i = begin; i < end; ++i) {
        double sum_x = mass[i] * body_force;
        double sum_z = 0.0;
        for (std::uint32_t e = row_start[i] - first; e < row_start[i + 1] - first; ++e) {
          sum_x += pair_fx[e];
          sum_z += pair_fz[e];
        }
        fx[i] = sum_x;
        fz[i] = sum_z;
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
