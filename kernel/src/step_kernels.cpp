// The per-step kernels, compiled once per instruction-set path (kernel/CMakeLists.txt gives
// each copy its -march and JAMFLOW_STEP_KERNELS, the name of its table). Everything here
// is internal to the object file or plain C (see step_kernels.hpp for why).
#include "step_kernels.hpp"

#include <math.h>
#include <omp.h>

#include "jamflow/contact_law.hpp"

#if defined(__AVX2__) || defined(__AVX512F__)
// GCC 12 warns that the AVX-512 intrinsics' own undefined pass-through operand may be used
// uninitialised (GCC bug 105593, fixed in GCC 13); the warning is about the header, not this code.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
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

constexpr std::uint32_t k_lanes = 8;             // VerletList::k_chunk
constexpr std::uint32_t k_second = 0x80000000u;  // VerletList::k_second
constexpr double k_plate_radius = 0.5;           // k_plate_diameter / 2

// The 8 lanes of a slot chunk as one vector (GCC/Clang vector extension: one AVX-512 register,
// or two or four narrower ones, whatever the target has).
using Lanes = double __attribute__((vector_size(k_lanes * sizeof(double))));
// Half of them (one AVX2 register). The contact law is instantiated on these plain vector types
// rather than on __m512d / __m256d, whose alias attributes a template argument would drop.
using HalfLanes = double __attribute__((vector_size(k_lanes / 2 * sizeof(double))));

inline std::size_t smaller(std::size_t a, std::size_t b) { return a < b ? a : b; }

// Runs `pass` (whose loops are orphaned `omp for` constructs) on a team of `threads`, or, for
// one thread, on the calling thread outside any parallel region. libgomp makes a team even for
// `if (false)` and every barrier of a team ends in a futex wake, a system call (4 per step,
// about 10 % of a one-thread step of (100, 100) on a KVM guest); an orphaned loop outside a
// region has no team, so its barrier returns at once. The loops and their arithmetic are the
// same either way.
template <class Pass> inline void on_threads(int threads, Pass&& pass) {
  if (threads > 1) {
#pragma omp parallel num_threads(threads)
    pass();
  } else {
    pass();
  }
}

#if !defined(__AVX512F__) && !defined(__AVX2__)
// Adds to the lanes the pair forces their slots name (see VerletList): record slot & ~k_second,
// negated when k_second is set; `width` slots of 8 lanes each.
inline void add_slot_records(const double* pair_forces, const std::uint32_t* slots, std::uint32_t width, Lanes& sum_x,
                             Lanes& sum_z) {
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    for (std::uint32_t l = 0; l < k_lanes; ++l) {
      const std::uint32_t entry = slots[l] & ~k_second;
      const bool second = (slots[l] & k_second) != 0;
      const double force_x = pair_forces[2 * static_cast<std::size_t>(entry)];
      const double force_z = pair_forces[2 * static_cast<std::size_t>(entry) + 1];
      sum_x[l] += second ? -force_x : force_x;
      sum_z[l] += second ? -force_z : force_z;
    }
  }
}
#endif

#if defined(__AVX512F__)
// The record layout (the AVX-512 and AVX2 paths): the pair loop reads each disk's x, z, vx, vz
// as one 32-byte record (ForceArrays::disk_records, packed at the start of the force pass);
// every path stores each pair force as one 16-byte (fx, fz) record
// (ForceArrays::pair_force_records), which the slot sums read back. Contiguous loads and
// shuffles instead of the hardware gathers, which on the AMD Zen 5 measured cost more than the
// arithmetic (docs/performance.md). The arithmetic is the scalar loop's, in double.

// The 8 records (x, z, vx, vz) at records + 4 index[l] as four vectors x, z, vx, vz of 8 lanes:
// two 256-bit loads per 512-bit register, then unpack and a two-source permute.
inline void load_records(const double* records, const std::uint32_t* index, __m512d& x, __m512d& z, __m512d& vx,
                         __m512d& vz) {
  const auto pair_of = [&](int low, int high) {
    return _mm512_insertf64x4(
        _mm512_zextpd256_pd512(_mm256_load_pd(records + 4 * static_cast<std::size_t>(index[low]))),
        _mm256_load_pd(records + 4 * static_cast<std::size_t>(index[high])), 1);
  };
  // a_l = (x_l z_l vx_l vz_l | x_l+4 z_l+4 vx_l+4 vz_l+4)
  const __m512d a0 = pair_of(0, 4), a1 = pair_of(1, 5), a2 = pair_of(2, 6), a3 = pair_of(3, 7);
  const __m512d x01 = _mm512_unpacklo_pd(a0, a1);  // x0 x1 vx0 vx1 x4 x5 vx4 vx5
  const __m512d z01 = _mm512_unpackhi_pd(a0, a1);  // z0 z1 vz0 vz1 z4 z5 vz4 vz5
  const __m512d x23 = _mm512_unpacklo_pd(a2, a3);
  const __m512d z23 = _mm512_unpackhi_pd(a2, a3);
  const __m512i even = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
  const __m512i odd = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
  x = _mm512_permutex2var_pd(x01, even, x23);
  vx = _mm512_permutex2var_pd(x01, odd, x23);
  z = _mm512_permutex2var_pd(z01, even, z23);
  vz = _mm512_permutex2var_pd(z01, odd, z23);
}

// add_slots for pair forces stored as (fx, fz) records: the 8 lanes' records are two 128-bit
// loads per 256-bit half, then one two-source permute for x and one for z.
inline void add_slot_records(const double* pair_forces, const std::uint32_t* slots, std::uint32_t width, Lanes& sum_x,
                             Lanes& sum_z) {
  __m512d x_lanes, z_lanes;
  __builtin_memcpy(&x_lanes, &sum_x, sizeof(x_lanes));
  __builtin_memcpy(&z_lanes, &sum_z, sizeof(z_lanes));
  const __m512i sign_bit = _mm512_set1_epi64(static_cast<long long>(0x8000000000000000ull));
  const __m512i x_of = _mm512_set_epi64(14, 12, 6, 4, 10, 8, 2, 0);
  const __m512i z_of = _mm512_set_epi64(15, 13, 7, 5, 11, 9, 3, 1);
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    const auto record = [&](int l) {
      return _mm_load_pd(pair_forces + 2 * static_cast<std::size_t>(slots[l] & ~k_second));
    };
    // a = records of lanes 0 1 4 5, b = of lanes 2 3 6 7
    const __m512d a = _mm512_insertf64x4(
        _mm512_zextpd256_pd512(_mm256_insertf128_pd(_mm256_castpd128_pd256(record(0)), record(1), 1)),
        _mm256_insertf128_pd(_mm256_castpd128_pd256(record(4)), record(5), 1), 1);
    const __m512d b = _mm512_insertf64x4(
        _mm512_zextpd256_pd512(_mm256_insertf128_pd(_mm256_castpd128_pd256(record(2)), record(3), 1)),
        _mm256_insertf128_pd(_mm256_castpd128_pd256(record(6)), record(7), 1), 1);
    const __m512d gx = _mm512_permutex2var_pd(a, x_of, b);
    const __m512d gz = _mm512_permutex2var_pd(a, z_of, b);
    // Lanes whose slot has k_second set (the sign bit of a 32-bit integer) take the negative.
    const __mmask8 second =
        _mm256_cmplt_epi32_mask(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots)), _mm256_setzero_si256());
    x_lanes = _mm512_add_pd(x_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gx), second,
                                                                               _mm512_castpd_si512(gx), sign_bit)));
    z_lanes = _mm512_add_pd(z_lanes, _mm512_castsi512_pd(_mm512_mask_xor_epi64(_mm512_castpd_si512(gz), second,
                                                                               _mm512_castpd_si512(gz), sign_bit)));
  }
  __builtin_memcpy(&sum_x, &x_lanes, sizeof(x_lanes));
  __builtin_memcpy(&sum_z, &z_lanes, sizeof(z_lanes));
}

// The pair forces of the 8 pairs from `begin` (lanes past `valid` <= 8 computed on disk 0 and
// not stored), as the scalar loop computes them: LinearSpringDashpot along the minimum-image
// normal, exactly 0 for pairs that do not touch. Raises `largest` to their (c - r) / r.
__attribute__((always_inline)) inline void pair_block(const double* records, const std::uint32_t* i_index,
                                                      const std::uint32_t* j_index, const double* pair_contact,
                                                      std::size_t begin, __mmask8 lanes_valid, __m512d length,
                                                      const BasicLinearSpringDashpot<Lanes>& law, double* pair_forces,
                                                      __m512d& largest) {
  __m512d xi, zi, vxi, vzi, xj, zj, vxj, vzj;
  load_records(records, i_index, xi, zi, vxi, vzi);
  load_records(records, j_index, xj, zj, vxj, vzj);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d half_length = _mm512_mul_pd(length, _mm512_set1_pd(0.5));
  __m512d dx = _mm512_sub_pd(xi, xj);
  // dx > L/2 ? dx - L : (dx < -L/2 ? dx + L : dx)
  const __mmask8 above = _mm512_cmp_pd_mask(dx, half_length, _CMP_GT_OQ);
  const __mmask8 below = _mm512_cmp_pd_mask(dx, _mm512_sub_pd(zero, half_length), _CMP_LT_OQ);
  dx = _mm512_mask_sub_pd(_mm512_mask_add_pd(dx, below, dx, length), above, dx, length);
  const __m512d dz = _mm512_sub_pd(zi, zj);
  const __m512d rsq = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dz, dz));
  const __m512d contact = _mm512_maskz_loadu_pd(lanes_valid, pair_contact + begin);
  const __m512d contact_sq = _mm512_mul_pd(contact, contact);
  const __mmask8 touching =
      _mm512_cmp_pd_mask(rsq, contact_sq, _CMP_LT_OQ) & _mm512_cmp_pd_mask(rsq, zero, _CMP_GT_OQ) & lanes_valid;
  // Lanes that do not touch take sqrt(c^2), a finite positive r, as the scalar loop does
  // (lanes past `valid`, whose c is 0, take 1).
  const __m512d r = _mm512_sqrt_pd(
      _mm512_mask_blend_pd(touching, _mm512_mask_blend_pd(lanes_valid, _mm512_set1_pd(1.0), contact_sq), rsq));
  const __m512d inv_r = _mm512_div_pd(_mm512_set1_pd(1.0), r);
  const __m512d nx = _mm512_mul_pd(dx, inv_r);
  const __m512d nz = _mm512_mul_pd(dz, inv_r);
  const __m512d normal_velocity =
      _mm512_fmadd_pd(_mm512_sub_pd(vxi, vxj), nx, _mm512_mul_pd(_mm512_sub_pd(vzi, vzj), nz));
  const __m512d magnitude = law.normal_force(r - contact, normal_velocity);
  // Stored as (fx, fz) records: lanes 0-3 then 4-7 interleaved.
  const __m512d force_x = _mm512_maskz_mul_pd(touching, magnitude, nx);
  const __m512d force_z = _mm512_maskz_mul_pd(touching, magnitude, nz);
  const __m512d low = _mm512_permutex2var_pd(force_x, _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0), force_z);
  const __m512d high = _mm512_permutex2var_pd(force_x, _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4), force_z);
  const __mmask16 record_lanes = static_cast<__mmask16>(_pdep_u32(lanes_valid, 0x5555u) * 3u);
  _mm512_mask_storeu_pd(pair_forces + 2 * begin, static_cast<__mmask8>(record_lanes), low);
  _mm512_mask_storeu_pd(pair_forces + 2 * begin + k_lanes, static_cast<__mmask8>(record_lanes >> 8), high);
  largest = _mm512_max_pd(largest, _mm512_maskz_mul_pd(touching, _mm512_sub_pd(contact, r), inv_r));
}

// The pair forces of blocks block_begin .. block_end of 8 pairs (the last block may be
// partial); returns their largest (c - r) / r, 0 if none touches.
double pair_blocks(const double* records, const std::uint32_t* first, const std::uint32_t* second,
                   const double* pair_contact, std::size_t pairs, std::size_t block_begin, std::size_t block_end,
                   double L, double k, double eta, double* pair_forces) {
  const __m512d length = _mm512_set1_pd(L);
  const BasicLinearSpringDashpot<Lanes> law{_mm512_set1_pd(k), _mm512_set1_pd(eta)};
  __m512d largest = _mm512_setzero_pd();
  std::size_t b = block_begin;
  for (; b < block_end && (b + 1) * k_lanes <= pairs; ++b) {
    const std::size_t begin = b * k_lanes;
    pair_block(records, first + begin, second + begin, pair_contact, begin, 0xFF, length, law, pair_forces, largest);
  }
  if (b < block_end) {  // the last, partial block
    const std::size_t begin = b * k_lanes;
    const std::size_t valid = pairs - begin;
    std::uint32_t i_index[k_lanes], j_index[k_lanes];
    for (std::size_t l = 0; l < k_lanes; ++l) {
      i_index[l] = l < valid ? first[begin + l] : 0;
      j_index[l] = l < valid ? second[begin + l] : 0;
    }
    pair_block(records, i_index, j_index, pair_contact, begin, static_cast<__mmask8>((1u << valid) - 1u), length, law,
               pair_forces, largest);
  }
  double lanes[k_lanes];
  _mm512_storeu_pd(lanes, largest);
  double result = 0.0;
  for (const double g : lanes) result = result > g ? result : g;
  return result;
}
#elif defined(__AVX2__)
// The AVX2 forms of the record layout's helpers above: 4 lanes per vector, a 4 x 4 transpose
// of four 256-bit record loads, blends and and-masks instead of mask registers.

// The 4 records at records + 4 index[l] as x, z, vx, vz of 4 lanes.
inline void load_records(const double* records, const std::uint32_t* index, __m256d& x, __m256d& z, __m256d& vx,
                         __m256d& vz) {
  const auto record = [&](int l) { return _mm256_load_pd(records + 4 * static_cast<std::size_t>(index[l])); };
  const __m256d r0 = record(0), r1 = record(1), r2 = record(2), r3 = record(3);
  const __m256d x01 = _mm256_unpacklo_pd(r0, r1);  // x0 x1 vx0 vx1
  const __m256d z01 = _mm256_unpackhi_pd(r0, r1);  // z0 z1 vz0 vz1
  const __m256d x23 = _mm256_unpacklo_pd(r2, r3);
  const __m256d z23 = _mm256_unpackhi_pd(r2, r3);
  x = _mm256_permute2f128_pd(x01, x23, 0x20);
  vx = _mm256_permute2f128_pd(x01, x23, 0x31);
  z = _mm256_permute2f128_pd(z01, z23, 0x20);
  vz = _mm256_permute2f128_pd(z01, z23, 0x31);
}

inline void add_slot_records(const double* pair_forces, const std::uint32_t* slots, std::uint32_t width, Lanes& sum_x,
                             Lanes& sum_z) {
  __m256d x_lanes[2], z_lanes[2];
  __builtin_memcpy(x_lanes, &sum_x, sizeof(x_lanes));
  __builtin_memcpy(z_lanes, &sum_z, sizeof(z_lanes));
  const __m256i sign_bit = _mm256_set1_epi64x(static_cast<long long>(0x8000000000000000ull));
  for (std::uint32_t s = 0; s < width; ++s, slots += k_lanes) {
    for (std::size_t half = 0; half < 2; ++half) {
      const std::uint32_t* quarter = slots + 4 * half;
      const auto record = [&](int l) {
        return _mm_load_pd(pair_forces + 2 * static_cast<std::size_t>(quarter[l] & ~k_second));
      };
      const __m256d a = _mm256_insertf128_pd(_mm256_castpd128_pd256(record(0)), record(1), 1);  // x0 z0 x1 z1
      const __m256d b = _mm256_insertf128_pd(_mm256_castpd128_pd256(record(2)), record(3), 1);  // x2 z2 x3 z3
      const __m256d gx = _mm256_permute4x64_pd(_mm256_unpacklo_pd(a, b), 0xD8);
      const __m256d gz = _mm256_permute4x64_pd(_mm256_unpackhi_pd(a, b), 0xD8);
      const __m128i slot = _mm_loadu_si128(reinterpret_cast<const __m128i*>(quarter));
      const __m256d flip = _mm256_castsi256_pd(_mm256_and_si256(_mm256_cvtepi32_epi64(slot), sign_bit));
      x_lanes[half] = _mm256_add_pd(x_lanes[half], _mm256_xor_pd(gx, flip));
      z_lanes[half] = _mm256_add_pd(z_lanes[half], _mm256_xor_pd(gz, flip));
    }
  }
  __builtin_memcpy(&sum_x, x_lanes, sizeof(x_lanes));
  __builtin_memcpy(&sum_z, z_lanes, sizeof(z_lanes));
}

// pair_block for 4 pairs from `begin`; `valid` has all bits set in the lanes to store.
__attribute__((always_inline)) inline void pair_block(const double* records, const std::uint32_t* i_index,
                                                      const std::uint32_t* j_index, const double* pair_contact,
                                                      std::size_t begin, __m256i valid, __m256d length,
                                                      const BasicLinearSpringDashpot<HalfLanes>& law,
                                                      double* pair_forces, __m256d& largest) {
  __m256d xi, zi, vxi, vzi, xj, zj, vxj, vzj;
  load_records(records, i_index, xi, zi, vxi, vzi);
  load_records(records, j_index, xj, zj, vxj, vzj);
  const __m256d lanes_valid = _mm256_castsi256_pd(valid);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d half_length = _mm256_mul_pd(length, _mm256_set1_pd(0.5));
  const __m256d dx_raw = _mm256_sub_pd(xi, xj);
  // dx > L/2 ? dx - L : (dx < -L/2 ? dx + L : dx)
  const __m256d above = _mm256_cmp_pd(dx_raw, half_length, _CMP_GT_OQ);
  const __m256d below = _mm256_cmp_pd(dx_raw, _mm256_sub_pd(zero, half_length), _CMP_LT_OQ);
  const __m256d dx = _mm256_blendv_pd(_mm256_blendv_pd(dx_raw, _mm256_add_pd(dx_raw, length), below),
                                      _mm256_sub_pd(dx_raw, length), above);
  const __m256d dz = _mm256_sub_pd(zi, zj);
  const __m256d rsq = _mm256_fmadd_pd(dx, dx, _mm256_mul_pd(dz, dz));
  const __m256d contact = _mm256_maskload_pd(pair_contact + begin, valid);
  const __m256d contact_sq = _mm256_mul_pd(contact, contact);
  const __m256d touching = _mm256_and_pd(
      _mm256_and_pd(_mm256_cmp_pd(rsq, contact_sq, _CMP_LT_OQ), _mm256_cmp_pd(rsq, zero, _CMP_GT_OQ)), lanes_valid);
  const __m256d r =
      _mm256_sqrt_pd(_mm256_blendv_pd(_mm256_blendv_pd(_mm256_set1_pd(1.0), contact_sq, lanes_valid), rsq, touching));
  const __m256d inv_r = _mm256_div_pd(_mm256_set1_pd(1.0), r);
  const __m256d nx = _mm256_mul_pd(dx, inv_r);
  const __m256d nz = _mm256_mul_pd(dz, inv_r);
  const __m256d normal_velocity =
      _mm256_fmadd_pd(_mm256_sub_pd(vxi, vxj), nx, _mm256_mul_pd(_mm256_sub_pd(vzi, vzj), nz));
  const __m256d magnitude = law.normal_force(r - contact, normal_velocity);
  const __m256d force_x = _mm256_and_pd(touching, _mm256_mul_pd(magnitude, nx));
  const __m256d force_z = _mm256_and_pd(touching, _mm256_mul_pd(magnitude, nz));
  const __m256d x0z0x2z2 = _mm256_unpacklo_pd(force_x, force_z);
  const __m256d x1z1x3z3 = _mm256_unpackhi_pd(force_x, force_z);
  // The records of lanes 0, 1 then 2, 3; each lane's mask widened to its record's two doubles.
  const __m256i valid_low = _mm256_permute4x64_epi64(valid, 0x50);   // lanes 0 0 1 1
  const __m256i valid_high = _mm256_permute4x64_epi64(valid, 0xFA);  // lanes 2 2 3 3
  _mm256_maskstore_pd(pair_forces + 2 * begin, valid_low, _mm256_permute2f128_pd(x0z0x2z2, x1z1x3z3, 0x20));
  _mm256_maskstore_pd(pair_forces + 2 * begin + 4, valid_high, _mm256_permute2f128_pd(x0z0x2z2, x1z1x3z3, 0x31));
  largest = _mm256_max_pd(largest, _mm256_and_pd(touching, _mm256_mul_pd(_mm256_sub_pd(contact, r), inv_r)));
}

double pair_blocks(const double* records, const std::uint32_t* first, const std::uint32_t* second,
                   const double* pair_contact, std::size_t pairs, std::size_t block_begin, std::size_t block_end,
                   double L, double k, double eta, double* pair_forces) {
  const __m256d length = _mm256_set1_pd(L);
  const BasicLinearSpringDashpot<HalfLanes> law{_mm256_set1_pd(k), _mm256_set1_pd(eta)};
  __m256d largest = _mm256_setzero_pd();
  const std::size_t end = smaller(block_end * k_lanes, pairs);
  std::size_t begin = block_begin * k_lanes;
  for (; begin + 4 <= end; begin += 4)
    pair_block(records, first + begin, second + begin, pair_contact, begin, _mm256_set1_epi64x(-1), length, law,
               pair_forces, largest);
  if (begin < end) {  // the last, partial quarter
    const std::size_t valid = end - begin;
    std::uint32_t i_index[4], j_index[4];
    long long mask[4];
    for (std::size_t l = 0; l < 4; ++l) {
      i_index[l] = l < valid ? first[begin + l] : 0;
      j_index[l] = l < valid ? second[begin + l] : 0;
      mask[l] = l < valid ? -1 : 0;
    }
    pair_block(records, i_index, j_index, pair_contact, begin,
               _mm256_loadu_si256(reinterpret_cast<const __m256i*>(mask)), length, law, pair_forces, largest);
  }
  double lanes[4];
  _mm256_storeu_pd(lanes, largest);
  double result = 0.0;
  for (const double g : lanes) result = result > g ? result : g;
  return result;
}
#endif

// One thread's part of the force loop (its loops are orphaned `omp for` constructs: see
// on_threads). Each thread keeps its own maxima and takes them into `maxima` at the end (exact:
// a maximum does not depend on the order), so no loop needs a reduction clause, which an
// orphaned loop may only put on a variable shared in the region.
template <bool kick> void force_pass(const ForceArrays& a, ForceMaxima& maxima) {
  double max_overlap_fraction = 0.0;    // this thread's largest (c - r) / r over its pairs
  double plate_overlap_fraction = 0.0;  // and (c - r) / c over its plate contacts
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
#if !defined(__AVX512F__) && !defined(__AVX2__)
  const double half_L = 0.5 * L;
#endif
  const double k = a.k;
  const double eta = a.eta;
  const LinearSpringDashpot law{k, eta};
  const double body_force = a.body_force;
  // The force of pair p on its first disk goes to record p; record `pairs` stays 0.
  double* pair_forces = a.pair_force_records;
  const std::uint32_t* near = a.near_plates;
  const double half_height = a.half_height;
  double* received_x_of = a.plate_received_x;
  double* received_z_of = a.plate_received_z;
  std::uint8_t* is_top_of = a.plate_is_top;

#if defined(__AVX512F__) || defined(__AVX2__)
  // Each pair once (the half list), 8 pairs at a time (two blocks of 4 on AVX2), its inputs
  // read as one 32-byte record per disk, packed here, instead of eight gathers.
  double* records = a.disk_records;
  if (!a.records_packed) {
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      records[4 * i + 0] = x[i];
      records[4 * i + 1] = z[i];
      records[4 * i + 2] = vx[i];
      records[4 * i + 3] = vz[i];
    }
  }
  // One range of blocks per thread (the pair forces do not depend on how they are split).
  const std::size_t blocks = (pairs + lanes - 1) / lanes;
  const std::size_t parts = static_cast<std::size_t>(a.threads > 1 ? a.threads : 1);
#pragma omp for schedule(static)
  for (std::size_t part = 0; part < parts; ++part) {
    const double g = pair_blocks(records, first, second, pair_contact, pairs, blocks * part / parts,
                                 blocks * (part + 1) / parts, L, k, eta, pair_forces);
    max_overlap_fraction = max_overlap_fraction > g ? max_overlap_fraction : g;
  }
#else
  // Each pair once (the half list), vectorised: no dependence between pairs, and pairs that
  // do not touch give exactly 0 through selects, not branches.
  // This thread's range of pairs (the forces do not depend on the split).
  const auto thread = static_cast<std::size_t>(omp_get_thread_num());
  const auto team = static_cast<std::size_t>(omp_get_num_threads());
#pragma omp simd reduction(max : max_overlap_fraction)
  for (std::size_t p = pairs * thread / team; p < pairs * (thread + 1) / team; ++p) {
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
    const double magnitude = law.normal_force(r - contact, normal_velocity);
    const double force_x = touching ? magnitude * nx : 0.0;
    const double force_z = touching ? magnitude * nz : 0.0;
    pair_forces[2 * p] = force_x;
    pair_forces[2 * p + 1] = force_z;
    const double overlap_per_distance = touching ? (contact - r) * inv_r : 0.0;
    max_overlap_fraction = max_overlap_fraction > overlap_per_distance ? max_overlap_fraction : overlap_per_distance;
  }
#pragma omp barrier
#endif
  // Each chunk of 8 disks sums the body force and then its slots in order, 8 lanes at a
  // time, so no thread writes another's disks and the sums do not depend on the thread count.
  // Then the chunk's disks near a plate add their plate contacts in lattice order (then
  // their kick) and record what they received, which the caller's tallies sum in list
  // order, so the tallies do not depend on the thread count either.
#pragma omp for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::size_t base = c * lanes;
    const std::size_t valid = smaller(lanes, n - base);
    Lanes sum_x{}, sum_z{};
    for (std::size_t l = 0; l < valid; ++l) sum_x[l] = mass[base + l] * body_force;
    add_slot_records(pair_forces, slot_pair + chunk_offset[c], chunk_width[c], sum_x, sum_z);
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
      received_x_of[e] = received_x;
      received_z_of[e] = received_z;
      is_top_of[e] = top;
      if constexpr (kick) {
        vx[i] += half_dt * fx[i] * inv_mass[i];
        vz[i] += half_dt * fz[i] * inv_mass[i];
      }
    }
  }
#pragma omp critical(jamflow_force_maxima)
  {
    // As the loops take a maximum: a NaN (a blown-up contact) wins, so the caller sees it.
    const double pair = maxima.pair_overlap_per_distance, plate = maxima.plate_overlap_fraction;
    maxima.pair_overlap_per_distance = pair > max_overlap_fraction ? pair : max_overlap_fraction;
    maxima.plate_overlap_fraction = plate > plate_overlap_fraction ? plate : plate_overlap_fraction;
  }
}

// The force loop; with kick, also the second velocity-Verlet half-step v += dt F / 2m of every
// disk as soon as its force is complete (the disks near a plate after their plate contacts,
// which see the half-step velocities), with second_half's arithmetic.
template <bool kick> ForceMaxima contact_forces(const ForceArrays& a) {
  ForceMaxima maxima;
  on_threads(a.threads, [&] { force_pass<kick>(a, maxima); });
  return maxima;
}

ForceMaxima forces(const ForceArrays& arrays, bool kick) {
  return kick ? contact_forces<true>(arrays) : contact_forces<false>(arrays);
}

void first_half_pass(const HalfStepArrays& a) {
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
#pragma omp for simd schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
    x[i] += dt * vx[i];
    z[i] += dt * vz[i];
  }
}

void first_half(const HalfStepArrays& a) {
  on_threads(a.threads, [&] { first_half_pass(a); });
}

// The first half-step of rows of cells with their displacement extremes; with records, also
// each disk's (x, z, vx, vz) record for the force pass that follows (the record paths only).
template <bool records> void first_half_rows_pass(const HalfStepArrays& a, const RowArrays& rows) {
  const double dt = a.dt;
  const double half_dt = 0.5 * dt;
  double* x = a.x;
  double* z = a.z;
  double* vx = a.vx;
  double* vz = a.vz;
  double* record = a.disk_records;
  const double* fx = a.fx;
  const double* fz = a.fz;
  const double* inv_mass = a.inv_mass;
  const double* x0 = rows.x0;
  const double* z0 = rows.z0;
  const std::uint32_t* row_start = rows.row_start;
  RowExtremes* out = rows.out;
  const std::size_t row_count = rows.rows;
  // Minima and maxima are exact in any order, so threads cannot change them.
#pragma omp for schedule(static)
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
      if constexpr (records) {
        record[4 * i + 0] = x[i];
        record[4 * i + 1] = z[i];
        record[4 * i + 2] = vx[i];
        record[4 * i + 3] = vz[i];
      }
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

template <bool records> void first_half_rows(const HalfStepArrays& a, const RowArrays& rows) {
  on_threads(a.threads, [&] { first_half_rows_pass<records>(a, rows); });
}

void first_half_with_rows(const HalfStepArrays& a, const RowArrays& rows) {
#if defined(__AVX512F__) || defined(__AVX2__)
  if (a.disk_records != nullptr) {
    first_half_rows<true>(a, rows);
    return;
  }
#endif
  first_half_rows<false>(a, rows);
}

void second_half_pass(const HalfStepArrays& a) {
  const std::size_t n = a.n;
  const double half_dt = 0.5 * a.dt;
  double* vx = a.vx;
  double* vz = a.vz;
  const double* fx = a.fx;
  const double* fz = a.fz;
  const double* inv_mass = a.inv_mass;
#pragma omp for simd schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
  }
}

void second_half(const HalfStepArrays& a) {
  on_threads(a.threads, [&] { second_half_pass(a); });
}

}  // namespace

extern const Kernels JAMFLOW_STEP_KERNELS{JAMFLOW_STEP_KERNELS_PATH, forces, first_half, first_half_with_rows,
                                          second_half};

}  // namespace jamflow::step_kernels
