// The per-step kernels, compiled once per instruction-set path (kernel/CMakeLists.txt gives
// each copy its -march and JAMFLOW_STEP_KERNELS, the name of its table). Everything here
// is internal to the object file or plain C (see step_kernels.hpp for why).
#include "step_kernels.hpp"

#include <math.h>

#if defined(__AVX2__) || defined(__AVX512F__)
#include <immintrin.h>
#endif

#ifndef JAMFLOW_STEP_KERNELS
#error "JAMFLOW_STEP_KERNELS (the name of this path's table) must be defined by the build"
#endif
#ifndef JAMFLOW_STEP_KERNELS_PATH
#error "JAMFLOW_STEP_KERNELS_PATH (the name of this path) must be defined by the build"
#endif

namespace jamflow::step_kernels {

namespace {

constexpr std::uint32_t k_lanes = 8;                   // VerletList::k_chunk
constexpr std::uint32_t k_second = 0x80000000u;        // VerletList::k_second
constexpr double k_plate_radius = 0.5;                 // k_plate_diameter / 2

// The 8 lanes of a slot chunk as one vector (GCC/Clang vector extension: one AVX-512 register,
// or two or four narrower ones, whatever the target has).
using Lanes = double __attribute__((vector_size(k_lanes * sizeof(double))));

inline std::size_t smaller(std::size_t a, std::size_t b) { return a < b ? a : b; }

// Adds to the lanes the pair forces their slots name (see VerletList): entry slot & ~k_second
// of the buffers, negated when k_second is set; `width` slots of 8 lanes each.
inline void add_slots(const double* pair_fx, const double* pair_fz, const std::uint32_t* slots, std::uint32_t width,
                      Lanes& sum_x, Lanes& sum_z) {
#if defined(__AVX512F__)
  __m512d x_lanes, z_lanes;
  __builtin_memcpy(&x_lanes, &sum_x, sizeof(x_lanes));
  __builtin_memcpy(&z_lanes, &sum_z, sizeof(z_lanes));
  const __m256i index_mask = _mm256_set1_epi32(static_cast<int>(~k_second));
  const __m512i sign_bit = _mm512_set1_epi64(static_cast<long long>(0x8000000000000000ull));
  // Masked gathers with a defined source (the unmasked intrinsics read an undefined one).
  const __m512d zero = _mm512_setzero_pd();
  const __mmask8 all = 0xFF;
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    const __m256i slot = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots));
    const __m256i index = _mm256_and_si256(slot, index_mask);
    // Lanes whose slot has k_second set (the sign bit of a 32-bit integer) take the negative.
    const __mmask8 second = _mm256_cmplt_epi32_mask(slot, _mm256_setzero_si256());
    const __m512d gx = _mm512_mask_i32gather_pd(zero, all, index, pair_fx, 8);
    const __m512d gz = _mm512_mask_i32gather_pd(zero, all, index, pair_fz, 8);
    x_lanes = _mm512_add_pd(x_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gx), second, _mm512_castpd_si512(gx), sign_bit)));
    z_lanes = _mm512_add_pd(z_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gz), second, _mm512_castpd_si512(gz), sign_bit)));
  }
  __builtin_memcpy(&sum_x, &x_lanes, sizeof(x_lanes));
  __builtin_memcpy(&sum_z, &z_lanes, sizeof(z_lanes));
#elif defined(__AVX2__)
  // Two halves of 4 lanes: 4-wide gathers, the sign flipped by xor with the slot's sign bit
  // widened to 64 bits.
  __m256d x_lanes[2], z_lanes[2];
  __builtin_memcpy(x_lanes, &sum_x, sizeof(x_lanes));
  __builtin_memcpy(z_lanes, &sum_z, sizeof(z_lanes));
  const __m128i index_mask = _mm_set1_epi32(static_cast<int>(~k_second));
  const __m256i sign_bit = _mm256_set1_epi64x(static_cast<long long>(0x8000000000000000ull));
  const __m256d zero = _mm256_setzero_pd();
  const __m256d all = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    for (int half = 0; half < 2; ++half) {
      const __m128i slot = _mm_loadu_si128(reinterpret_cast<const __m128i*>(slots + 4 * half));
      const __m128i index = _mm_and_si128(slot, index_mask);
      const __m256d flip = _mm256_castsi256_pd(_mm256_and_si256(_mm256_cvtepi32_epi64(slot), sign_bit));
      const __m256d gx = _mm256_mask_i32gather_pd(zero, pair_fx, index, all, 8);
      const __m256d gz = _mm256_mask_i32gather_pd(zero, pair_fz, index, all, 8);
      x_lanes[half] = _mm256_add_pd(x_lanes[half], _mm256_xor_pd(gx, flip));
      z_lanes[half] = _mm256_add_pd(z_lanes[half], _mm256_xor_pd(gz, flip));
    }
  }
  __builtin_memcpy(&sum_x, x_lanes, sizeof(x_lanes));
  __builtin_memcpy(&sum_z, z_lanes, sizeof(z_lanes));
#else
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    for (std::uint32_t l = 0; l < k_lanes; ++l) {
      const std::uint32_t entry = slots[l] & ~k_second;
      const bool second = (slots[l] & k_second) != 0;
      sum_x[l] += second ? -pair_fx[entry] : pair_fx[entry];
      sum_z[l] += second ? -pair_fz[entry] : pair_fz[entry];
    }
  }
#endif
}

// The force loop; with kick, also the second velocity-Verlet half-step v += dt F / 2m of every
// disk as soon as its force is complete (the disks near a plate after their plate contacts,
// which see the half-step velocities), with second_half's arithmetic.
template <bool kick>
ForceMaxima contact_forces(const ForceArrays& a) {
  const std::size_t n = a.n;
  const double* x = a.x;
  const double* z = a.z;
  double* vx = a.vx;
  double* vz = a.vz;
  const double* inv_mass = a.inv_mass;
  const double half_dt = 0.5 * a.dt;
  const std::uint32_t* near_begin = a.chunk_near_begin;
  const double* radius = a.radius;
  const double* mass = a.mass;
  double* fx = a.fx;
  double* fz = a.fz;
  const std::uint32_t* slot_pair = a.slot_pair;
  const std::uint32_t* first = a.pair_first;
  const std::uint32_t* second = a.pair_second;
  const std::uint32_t* chunk_offset = a.chunk_offset;
  const std::uint32_t* chunk_width = a.chunk_width;
  const std::size_t pairs = a.pairs;
  const double* pair_contact = a.pair_contact;
  const std::size_t chunks = a.chunks;
  constexpr std::size_t lanes = k_lanes;
  const double L = a.L;
  const double half_L = 0.5 * L;
  const double k = a.k;
  const double eta = a.eta;
  const double body_force = a.body_force;
  const int threads = a.threads;
  // The force of pair p on its first disk goes to entry p; entry `pairs` stays 0.
  double* pair_fx = a.pair_fx;
  double* pair_fz = a.pair_fz;
  double max_overlap_fraction = 0.0;
  double plate_overlap_fraction = 0.0;
  const std::uint32_t* near = a.near_plates;
  const double half_height = a.half_height;
  double* received_x_of = a.plate_received_x;
  double* received_z_of = a.plate_received_z;
  std::uint8_t* is_top_of = a.plate_is_top;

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
      const double r = sqrt(touching ? rsq : contact * contact);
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
    // their kick) and record what they received, which the caller's tallies sum in list
    // order, so the tallies do not depend on the thread count either.
#pragma omp for schedule(static) reduction(max : plate_overlap_fraction)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t base = c * lanes;
      const std::size_t valid = smaller(lanes, n - base);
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
      for (std::size_t e = near_begin[c]; e < near_begin[c + 1]; ++e) {
        const std::uint32_t i = near[e];
        const double xi = x[i];
        const double contact = radius[i] + k_plate_radius;
        const bool top = z[i] > 0.0;
        const double dz = top ? z[i] - half_height : z[i] + half_height;
        double received_x = 0.0, received_z = 0.0;
        if (fabs(dz) < contact) {
          const long first_plate = static_cast<long>(ceil(xi - contact));
          const long last_plate = static_cast<long>(floor(xi + contact));
          for (long plate = first_plate; plate <= last_plate; ++plate) {
            const double dx = xi - static_cast<double>(plate);
            const double rsq = dx * dx + dz * dz;
            if (!(rsq < contact * contact && rsq > 0.0)) continue;
            const double r = sqrt(rsq);
            const double nx = dx / r;
            const double nz = dz / r;
            const double normal_velocity = vx[i] * nx + vz[i] * nz;  // plates never move
            const double magnitude = -(k * (r - contact) + eta * normal_velocity);  // LinearSpringDashpot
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
        received_x_of[e] = received_x;
        received_z_of[e] = received_z;
        is_top_of[e] = top;
        if constexpr (kick) {
          vx[i] += half_dt * fx[i] * inv_mass[i];
          vz[i] += half_dt * fz[i] * inv_mass[i];
        }
      }
    }
  }
  return ForceMaxima{max_overlap_fraction, plate_overlap_fraction};
}

ForceMaxima forces(const ForceArrays& arrays, bool kick) {
  return kick ? contact_forces<true>(arrays) : contact_forces<false>(arrays);
}

void first_half(const HalfStepArrays& a) {
  const std::size_t n = a.n;
  const double dt = a.dt;
  const double half_dt = 0.5 * dt;
  double* x = a.x;
  double* z = a.z;
  double* vx = a.vx;
  double* vz = a.vz;
  const double* fx = a.fx;
  const double* fz = a.fz;
  const double* inv_mass = a.inv_mass;
#pragma omp parallel for simd num_threads(a.threads) if (a.threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
    x[i] += dt * vx[i];
    z[i] += dt * vz[i];
  }
}

void first_half_with_rows(const HalfStepArrays& a, const RowArrays& rows) {
  const double dt = a.dt;
  const double half_dt = 0.5 * dt;
  double* x = a.x;
  double* z = a.z;
  double* vx = a.vx;
  double* vz = a.vz;
  const double* fx = a.fx;
  const double* fz = a.fz;
  const double* inv_mass = a.inv_mass;
  const double* x0 = rows.x0;
  const double* z0 = rows.z0;
  const std::uint32_t* row_start = rows.row_start;
  RowExtremes* out = rows.out;
  const std::size_t row_count = rows.rows;
  // Minima and maxima are exact in any order, so threads cannot change them.
#pragma omp parallel for num_threads(a.threads) if (a.threads > 1) schedule(static)
  for (std::size_t r = 0; r < row_count; ++r) {
    const std::size_t begin = row_start[r];
    const std::size_t end = row_start[r + 1];
    double low = __builtin_inf();
    double high = -low;
    double dz_max = 0.0;
    int not_finite = 0;
#pragma omp simd reduction(min : low) reduction(max : high) reduction(max : dz_max) reduction(| : not_finite)
    for (std::size_t i = begin; i < end; ++i) {
      vx[i] += half_dt * fx[i] * inv_mass[i];
      vz[i] += half_dt * fz[i] * inv_mass[i];
      x[i] += dt * vx[i];
      z[i] += dt * vz[i];
      const double dx = x[i] - x0[i];
      const double dz = z[i] - z0[i];
      low = low < dx ? low : dx;
      high = high > dx ? high : dx;
      dz_max = dz_max > dz * dz ? dz_max : dz * dz;
      not_finite |= static_cast<int>(!(dx * dx + dz * dz < __DBL_MAX__));
    }
    out[r].empty = begin == end;
    out[r].min_dx = low;
    out[r].max_dx = high;
    out[r].max_dz_squared = dz_max;
    out[r].not_finite = not_finite != 0;
  }
}

void second_half(const HalfStepArrays& a) {
  const std::size_t n = a.n;
  const double half_dt = 0.5 * a.dt;
  double* vx = a.vx;
  double* vz = a.vz;
  const double* fx = a.fx;
  const double* fz = a.fz;
  const double* inv_mass = a.inv_mass;
#pragma omp parallel for simd num_threads(a.threads) if (a.threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
  }
}

}  // namespace

extern const Kernels JAMFLOW_STEP_KERNELS{JAMFLOW_STEP_KERNELS_PATH, forces, first_half, first_half_with_rows,
                                          second_half};

}  // namespace jamflow::step_kernels
