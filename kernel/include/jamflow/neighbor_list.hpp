// Verlet neighbour list with a skin, built from a cell list, plus the static list of disks
// near the plates.
#pragma once

#include <cstdint>
#include <vector>

#include "jamflow/state.hpp"

namespace jamflow {

// The extremes of the displacements (since the last build) of the disks of one row of cells:
// what the rebuild criterion needs to know about that row.
struct RowDisplacement {
  double min_dx = 0, max_dx = 0;  // range of the x displacements
  double max_dz_squared = 0;      // largest squared z displacement
  bool empty = true;
  bool not_finite = false;  // some displacement was NaN or infinite
};

// True when the rows' displacements no longer prove that every pair that can touch is listed.
// Rows are the rows of cells of the build (reference z bands at least 2 r_max + skin wide),
// in order. The proof: a pair not listed was at least d_ij + skin apart at the build, so it
// cannot touch while |dr_i - dr_j| < skin. Subtracting a row's common x shift c (the midrange
// of its x displacements) bounds every disk of row a by dev_a = sqrt(halfrange_a^2 +
// max dz^2), so |dr_i - dr_j| <= dev_a + dev_b + |c_a - c_b| for i in row a and j in row b.
// While every dev is below skin/2, |dz| < skin/2 for every disk, so a pair that touches now
// (|z_i - z_j| < 2 r_max) had reference z's less than 2 r_max + skin apart: its rows are the
// same or adjacent. So it suffices that 2 dev_a < skin for every row and dev_a + dev_b +
// |c_a - c_b| < skin for adjacent rows (checked with a relative margin of 1e-9 for rounding).
// The same dz bound keeps the near-plate list valid (a disk needs dz > skin to reach a plate
// it was not near). A plug that moves rigidly changes no pair distance and triggers nothing;
// with one row (disks not in cell order) this is the system-wide common-shift criterion.
bool rows_need_rebuild(const std::vector<RowDisplacement>& rows, double skin);

// A half list (each pair once) of all pairs closer than d_ij + skin at the last build, and a
// slot layout for summing pair forces per disk. Pair p is (pair_first()[p], pair_second()[p]);
// the force loop stores its force on the first disk at index p of a pair-force buffer of
// pairs() + 1 entries (the last one always 0). The slots say what each disk sums, in chunks of
// 8 disks ("sliced ELLPACK"): chunk c holds disks 8c .. 8c+7, chunk_width()[c] slots each,
// slot s of lane l at chunk_offset()[c] + 8 s + l, holding a pair index, with k_second set
// when the disk is that pair's second disk (the force is then the opposite). A disk's slots
// hold its pairs as first disk (in pair order), then as second (in pair order); slots past
// its pair count name the zero entry. Summing a chunk is then 8-wide gathers and adds, in a
// fixed order per disk: the force loop runs on any number of threads with the same result.
//
// The list is a pure function of the reference positions and the particle order, so a state
// restored from a checkpoint rebuilds exactly the list the uninterrupted run had.
class VerletList {
 public:
  static constexpr std::uint32_t k_chunk = 8;
  static constexpr std::uint32_t k_second = 0x80000000u;

  explicit VerletList(double skin = 0.3) : m_skin(skin) {}

  // Wraps x into [0, L), re-sorts the disks by cell (every per-disk column of the state is
  // permuted alike; see order()), records the reference positions and builds the list. The
  // first build of a list (no reference positions yet, or another disk count) keeps the order,
  // so indices a caller set up stay valid until the list first rebuilds during a run.
  void rebuild(State& state);
  // Builds from the reference positions already stored (used after a checkpoint restore).
  void build_from_reference(const State& state);
  // True when the displacements since the build no longer prove the list complete (see
  // rows_need_rebuild).
  bool needs_rebuild(const State& state) const;

  double skin() const { return m_skin; }
  // Threads for the loops over the list (rebuild, forces, integration). Never changes results.
  void set_threads(int threads) { m_threads = threads < 1 ? 1 : threads; }
  int threads() const { return m_threads; }
  // The reordering done by the last rebuild: the disk now at index i was at order()[i]. Empty
  // when the last rebuild kept the order.
  const std::vector<std::uint32_t>& order() const { return m_order; }
  std::int64_t builds() const { return m_builds; }

  std::size_t pairs() const { return m_pair_first.size(); }
  const std::vector<std::uint32_t>& pair_first() const { return m_pair_first; }
  const std::vector<std::uint32_t>& pair_second() const { return m_pair_second; }
  // r_i + r_j of each pair at the build (radii change only through a rebuild: the relaxation's
  // growth stages rebuild the list).
  const std::vector<double>& pair_contact() const { return m_pair_contact; }
  const std::vector<std::uint32_t>& slot_pair() const { return m_slot_pair; }
  const std::vector<std::uint32_t>& chunk_offset() const { return m_chunk_offset; }
  const std::vector<std::uint32_t>& chunk_width() const { return m_chunk_width; }
  std::size_t slots() const { return m_slot_pair.size(); }
  // Disks that were within reach of a plate (z beyond H/2 - r_i - 1/2 - skin) at the build.
  const std::vector<std::uint32_t>& near_plates() const { return m_near_plates; }
  // The disks of chunk c in near_plates() are near_plates()[k] for k in
  // chunk_near_plates_begin()[c] .. chunk_near_plates_begin()[c + 1].
  const std::vector<std::uint32_t>& chunk_near_plates_begin() const { return m_chunk_near_begin; }
  // The disks of row r of cells are row_start()[r] .. row_start()[r + 1]: the rows of the
  // rebuild criterion (one row of all disks when they are not in cell order).
  const std::vector<std::uint32_t>& row_start() const { return m_row_start; }

  // The pair forces as (fx, fz) records of pairs() + 1 entries, the last one 0 (the entry the
  // slots' padding names). Scratch of the force loop, owned here so that simulations on
  // different threads never share one.
  double* pair_force_records() const { return m_pair_force_records.data(); }

  std::vector<double> x_reference, z_reference;

 private:
  // The pairs and slots, from the cells of the reference positions (m_cell_of, m_cell_start,
  // and, unless in_cell_order (the members are then 0 .. n-1 in order), m_cell_members and
  // m_member_position).
  void build_pairs(const State& state, bool in_cell_order);

  double m_skin;
  int m_threads = 1;
  std::vector<std::uint32_t> m_order;
  std::int64_t m_builds = 0;
  std::vector<std::uint32_t> m_pair_first, m_pair_second, m_slot_pair;
  std::vector<double> m_pair_contact;
  std::vector<std::uint32_t> m_chunk_offset, m_chunk_width;
  std::vector<std::uint32_t> m_near_plates;
  std::vector<std::uint32_t> m_chunk_near_begin;
  std::vector<std::uint32_t> m_row_start;
  mutable std::vector<double> m_pair_force_records;
  // Scratch for the build, kept to avoid reallocating at every build.
  std::vector<std::uint32_t> m_cell_of, m_cell_start, m_cell_members, m_member_position;
  std::vector<std::uint32_t> m_first_count, m_second_count, m_second_cursor;
  std::vector<std::vector<std::uint32_t>> m_block_pairs;
  std::vector<double> m_permute_scratch;
};

}  // namespace jamflow
