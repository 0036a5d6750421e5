// The force loop: pair forces over the half list (parallel, vectorised), summed per disk over
// its slots; and energies over the contacts.
#include "jamflow/forces.hpp"

#include <algorithm>
#include <cstring>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <omp.h>

namespace jamflow {

namespace {

// The 8 lanes of a slot chunk as one vector (GCC/Clang vector extension: one AVX-512 register,
// or two or four narrower ones, whatever the target has).
constexpr std::size_t k_lanes = VerletList::k_chunk;
using Lanes = double __attribute__((vector_size(k_lanes * sizeof(double))));

// Adds to the lanes the pair forces their slots name (see VerletList): entry slot & ~k_second
// of the buffers, negated when k_second is set; `width` slots of 8 lanes each.
void add_slots(const double* pair_fx, const double* pair_fz, const std::uint32_t* slots, std::uint32_t width,
               Lanes& sum_x, Lanes& sum_z) {
#if defined(__AVX512F__)
  __m512d x_lanes, z_lanes;
  std::memcpy(&x_lanes, &sum_x, sizeof(x_lanes));
  std::memcpy(&z_lanes, &sum_z, sizeof(z_lanes));
  const __m256i index_mask = _mm256_set1_epi32(static_cast<int>(~VerletList::k_second));
  const __m512i sign_bit = _mm512_set1_epi64(static_cast<long long>(0x8000000000000000ull));
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    const __m256i slot = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots));
    const __m256i index = _mm256_and_si256(slot, index_mask);
    // Lanes whose slot has k_second set (the sign bit of a 32-bit integer) take the negative.
    const __mmask8 second = _mm512_cmplt_epi64_mask(_mm512_cvtepi32_epi64(slot), _mm512_setzero_si512());
    const __m512d gx = _mm512_i32gather_pd(index, pair_fx, 8);
    const __m512d gz = _mm512_i32gather_pd(index, pair_fz, 8);
    x_lanes = _mm512_add_pd(x_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gx), second, _mm512_castpd_si512(gx), sign_bit)));
    z_lanes = _mm512_add_pd(z_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gz), second, _mm512_castpd_si512(gz), sign_bit)));
  }
  std::memcpy(&sum_x, &x_lanes, sizeof(x_lanes));
  std::memcpy(&sum_z, &z_lanes, sizeof(z_lanes));
#else
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    for (std::size_t l = 0; l < k_lanes; ++l) {
      const std::uint32_t entry = slots[l] & ~VerletList::k_second;
      const bool second = (slots[l] & VerletList::k_second) != 0;
      sum_x[l] += second ? -pair_fx[entry] : pair_fx[entry];
      sum_z[l] += second ? -pair_fz[entry] : pair_fz[entry];
    }
  }
#endif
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
  const std::uint32_t* near_begin = list.chunk_near_plates_begin().data();
  const double* radius = state.radius.data();
  const double* mass = state.mass.data();
  double* fx = state.fx.data();
  double* fz = state.fz.data();
  const std::uint32_t* slot_pair = list.slot_pair().data();
  const std::uint32_t* first = list.pair_first().data();
  const std::uint32_t* second = list.pair_second().data();
  const std::uint32_t* chunk_offset = list.chunk_offset().data();
  const std::uint32_t* chunk_width = list.chunk_width().data();
  const std::size_t pairs = list.pairs();
  const double* pair_contact = list.pair_contact().data();
  const std::size_t chunks = list.chunk_width().size();
  constexpr std::size_t lanes = k_lanes;
  const double L = state.channel.L;
  const double half_L = 0.5 * L;
  const double k = law.k;
  const double eta = law.eta;
  const int threads = list.threads();
  // The force of pair p on its first disk goes to entry p; entry `pairs` stays 0.
  double* pair_fx = list.pair_force_x();
  double* pair_fz = list.pair_force_z();
  double max_overlap_fraction = 0.0;
  double plate_overlap_fraction = 0.0;
  const std::uint32_t* near = list.near_plates().data();
  const std::size_t near_count = list.near_plates().size();
  const double half_height = state.channel.half_height();
  static thread_local std::vector<double> plate_received_x, plate_received_z;
  static thread_local std::vector<std::uint8_t> plate_is_top;
  plate_received_x.resize(near_count);
  plate_received_z.resize(near_count);
  plate_is_top.resize(near_count);
  // Thread-local names mean another vector on each OpenMP thread: the loop uses these pointers.
  double* received_x_of = plate_received_x.data();
  double* received_z_of = plate_received_z.data();
  std::uint8_t* is_top_of = plate_is_top.data();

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
      const double contact = pair_contact[p];
      const bool touching = rsq < contact * contact && rsq > 0.0;
      const double r = std::sqrt(touching ? rsq : contact * contact);
      const double inv_r = 1.0 / r;
      const double nx = dx * inv_r;
      const double nz = dz * inv_r;
      const double normal_velocity = (vx[i] - vx[j]) * nx + (vz[i] - vz[j]) * nz;
      const double magnitude = -(k * (r - contact) + eta * normal_velocity);
      const double force_x = touching ? magnitude * nx : 0.0;
      const double force_z = touching ? magnitude * nz : 0.0;
      pair_fx[p] = force_x;
      pair_fz[p] = force_z;
      const double overlap_per_distance = touching ? (contact - r) * inv_r : 0.0;
      max_overlap_fraction = max_overlap_fraction > overlap_per_distance ? max_overlap_fraction : overlap_per_distance;
    }
    // Each chunk of 8 disks sums the body force and then its slots in order, 8 lanes at a
    // time, so no thread writes another's disks and the sums do not depend on the thread count.
    // Then the chunk's disks near a plate add their plate contacts in lattice order (then
    // their kick) and record what they received, which the tallies sum below in list order, so
    // the tallies do not depend on the thread count either.
#pragma omp for schedule(static) reduction(max : plate_overlap_fraction)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t base = c * lanes;
      const std::size_t valid = std::min(lanes, n - base);
      Lanes sum_x{}, sum_z{};
      for (std::size_t l = 0; l < valid; ++l) sum_x[l] = mass[base + l] * body_force;
      add_slots(pair_fx, pair_fz, slot_pair + chunk_offset[c], chunk_width[c], sum_x, sum_z);
      for (std::size_t l = 0; l < valid; ++l) {
        fx[base + l] = sum_x[l];
        fz[base + l] = sum_z[l];
      }
      if constexpr (kick) {
        // The chunk's disks near a plate are kicked after their plate contacts, below.
        std::uint32_t near_lanes = 0;
        for (std::size_t e = near_begin[c]; e < near_begin[c + 1]; ++e) near_lanes |= 1u << (near[e] - base);
        for (std::size_t l = 0; l < valid; ++l) {
          if ((near_lanes >> l) & 1u) continue;
          vx[base + l] += half_dt * fx[base + l] * inv_mass[base + l];
          vz[base + l] += half_dt * fz[base + l] * inv_mass[base + l];
        }
      }
      for (std::size_t k = near_begin[c]; k < near_begin[c + 1]; ++k) {
        const std::uint32_t i = near[k];
        const double xi = x[i];
        const double contact = radius[i] + 0.5 * k_plate_diameter;
        const bool top = z[i] > 0.0;
        const double dz = top ? z[i] - half_height : z[i] + half_height;
        double received_x = 0.0, received_z = 0.0;
        if (std::abs(dz) < contact) {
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
            received_x += force_x;
            received_z += force_z;
            const double fraction = (contact - r) / contact;
            plate_overlap_fraction = plate_overlap_fraction > fraction ? plate_overlap_fraction : fraction;
          }
        }
        received_x_of[k] = received_x;
        received_z_of[k] = received_z;
        is_top_of[k] = top;
        if constexpr (kick) {
          vx[i] += half_dt * fx[i] * inv_mass[i];
          vz[i] += half_dt * fz[i] * inv_mass[i];
        }
      }
    }
  }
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
  tally.max_overlap_fraction = std::max(max_overlap_fraction / (1.0 + max_overlap_fraction), plate_overlap_fraction);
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
