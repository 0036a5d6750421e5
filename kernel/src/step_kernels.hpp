// The per-step kernels (pair loop, slot sums, plate contacts, the velocity-Verlet half-steps)
// as compiled once per instruction-set path by step_kernels.cpp; kernel_path.cpp picks one at
// run time. Only plain arrays cross this seam: a path's object file then uses no inline C++
// code shared with the rest of the program (an AVX-512 copy of a header function chosen by
// the linker for every caller would crash on a CPU without AVX-512; the KernelPath test
// checks the objects for such shared definitions).
#pragma once

#include <cstddef>
#include <cstdint>

namespace jamflow::step_kernels {

// What the force pass reads and writes (see VerletList for the pair and slot layout).
struct ForceArrays {
  std::size_t n = 0, pairs = 0, chunks = 0, near_count = 0;
  const double *x = nullptr, *z = nullptr, *radius = nullptr, *mass = nullptr, *inv_mass = nullptr;
  double *vx = nullptr, *vz = nullptr, *fx = nullptr, *fz = nullptr;
  const std::uint32_t *pair_first = nullptr, *pair_second = nullptr;
  const double* pair_contact = nullptr;
  const std::uint32_t *slot_pair = nullptr, *chunk_offset = nullptr, *chunk_width = nullptr;
  const std::uint32_t *near_plates = nullptr, *chunk_near_begin = nullptr;
  // Scratch of 4 n doubles, 32-byte aligned (disk_record_scratch): a path that reads the pair
  // loop's inputs as one record per disk (x, z, vx, vz) packs them here first, unless
  // records_packed says first_half_with_rows already wrote them for this state; the other
  // paths leave it alone.
  double* disk_records = nullptr;
  bool records_packed = false;
  // Each pair's force on its first disk as one (fx, fz) record: 2 (pairs + 1) doubles, 16-byte
  // aligned, entry `pairs` 0 (VerletList::pair_force_records).
  double* pair_force_records = nullptr;
  // Per near-plate disk (in near_plates order): the force its plate contacts gave it, and
  // whether that plate is the top one.
  double *plate_received_x = nullptr, *plate_received_z = nullptr;
  std::uint8_t* plate_is_top = nullptr;
  double L = 0, half_height = 0, k = 0, eta = 0, body_force = 0, dt = 0;
  int threads = 1;
};

// The largest overlap measures of one pass: over the pairs (c - r) / r, over the plate
// contacts (c - r) / c.
struct ForceMaxima {
  double pair_overlap_per_distance = 0;
  double plate_overlap_fraction = 0;
};

// What a half-step reads and writes.
struct HalfStepArrays {
  std::size_t n = 0;
  double *x = nullptr, *z = nullptr, *vx = nullptr, *vz = nullptr;
  // When set, first_half_with_rows of a record path also writes each moved disk's record
  // (x, z, vx, vz) here, as the force pass would pack it (ForceArrays::disk_records).
  double* disk_records = nullptr;
  const double *fx = nullptr, *fz = nullptr, *inv_mass = nullptr;
  double dt = 0;
  int threads = 1;
};

// The rows of the rebuild criterion: row r is disks row_start[r] .. row_start[r + 1], and
// out[r] receives its displacement extremes since the reference positions x0, z0.
struct RowExtremes {
  double min_dx = 0, max_dx = 0, max_dz_squared = 0;
  bool empty = true, not_finite = false;
};
struct RowArrays {
  const double *x0 = nullptr, *z0 = nullptr;
  const std::uint32_t* row_start = nullptr;
  std::size_t rows = 0;
  RowExtremes* out = nullptr;
};

struct Kernels {
  const char* path;
  // Pair forces, slot sums plus body force, plate contacts; with kick, also the second
  // half-step of every disk as soon as its force is complete.
  ForceMaxima (*forces)(const ForceArrays&, bool kick);
  // v += dt F / 2m, x += dt v; the second form also fills the rows' displacement extremes.
  void (*first_half)(const HalfStepArrays&);
  void (*first_half_with_rows)(const HalfStepArrays&, const RowArrays&);
  // v += dt F / 2m.
  void (*second_half)(const HalfStepArrays&);
};

// One per compiled path (kernel/CMakeLists.txt says which are compiled).
extern const Kernels generic_kernels, avx2_kernels, avx512_kernels, native_kernels;

// The kernels of the path in use (see kernel_path.hpp).
const Kernels& active();

// The calling thread's record scratch for n disks (4 n doubles, 32-byte aligned), shared by the
// first half-step and the force pass of one velocity_verlet_step.
double* disk_record_scratch(std::size_t n);

}  // namespace jamflow::step_kernels
