// Verlet neighbour list with a skin, built from a cell list, plus the static list of disks
// near the plates.
#pragma once

#include <cstdint>
#include <vector>

#include "jamflow/state.hpp"

namespace jamflow {

// A full list (each pair twice: j under i and i under j) of all pairs closer than
// d_ij + skin at the last build, in compressed rows, each row in a fixed order (by cell, then
// by index). Each disk sums the forces of its own row, so the force loop needs no scatter and
// runs on any number of threads with the same result. It is rebuilt only when some disk has
// moved more than half the skin since the build (HOOMD's criterion), which keeps every pair
// that can touch listed.
//
// The list is a pure function of the reference positions and the particle order, so a state
// restored from a checkpoint rebuilds exactly the list the uninterrupted run had.
class VerletList {
 public:
  explicit VerletList(double skin = 0.3) : m_skin(skin) {}

  // Wraps x into [0, L), re-sorts the disks by cell (every per-disk column of the state is
  // permuted alike; see order()), records the reference positions and builds the list. The
  // first build of a list (no reference positions yet, or another disk count) keeps the order,
  // so indices a caller set up stay valid until the list first rebuilds during a run.
  void rebuild(State& state);
  // Builds from the reference positions already stored (used after a checkpoint restore).
  void build_from_reference(const State& state);
  // True when some disk has moved more than skin/2 since the last build.
  bool needs_rebuild(const State& state) const;

  double skin() const { return m_skin; }
  // Threads for the loops over the list (rebuild, forces, integration). Never changes results.
  void set_threads(int threads) { m_threads = threads < 1 ? 1 : threads; }
  int threads() const { return m_threads; }
  // The reordering done by the last rebuild: the disk now at index i was at order()[i]. Empty
  // when the last rebuild kept the order.
  const std::vector<std::uint32_t>& order() const { return m_order; }
  std::int64_t builds() const { return m_builds; }
  const std::vector<std::uint32_t>& row_start() const { return m_row_start; }
  const std::vector<std::uint32_t>& neighbors() const { return m_neighbors; }
  // The half list: pair h is (half_first()[h], half_second()[h]) with first < second, in the
  // order of the full list's rows. pair_of()[e] is the pair of full-list entry e, with
  // k_mirror set when the entry is the pair seen from its second disk (force of opposite sign).
  static constexpr std::uint32_t k_mirror = 0x80000000u;
  const std::vector<std::uint32_t>& half_first() const { return m_half_first; }
  const std::vector<std::uint32_t>& half_second() const { return m_half_second; }
  const std::vector<std::uint32_t>& pair_of() const { return m_pair_of; }
  // Where pair h sits in the full list: entry_of_first()[h] in the row of its first disk,
  // entry_of_second()[h] in the row of its second.
  const std::vector<std::uint32_t>& entry_of_first() const { return m_entry_of_first; }
  const std::vector<std::uint32_t>& entry_of_second() const { return m_entry_of_second; }
  // Disks that were within reach of a plate (z beyond H/2 - r_i - 1/2 - skin) at the build.
  const std::vector<std::uint32_t>& near_plates() const { return m_near_plates; }

  std::vector<double> x_reference, z_reference;

 private:
  double m_skin;
  int m_threads = 1;
  std::vector<std::uint32_t> m_order;
  std::int64_t m_builds = 0;
  std::vector<std::uint32_t> m_row_start;
  std::vector<std::uint32_t> m_neighbors;
  std::vector<std::uint32_t> m_near_plates;
  // Scratch for the cell list, kept to avoid reallocating at every build.
  std::vector<std::uint32_t> m_cell_of, m_cell_start, m_cell_members;
  std::vector<std::uint32_t> m_half_first, m_half_second, m_pair_of;
  std::vector<std::uint32_t> m_entry_of_first, m_entry_of_second;
  std::vector<std::vector<std::uint32_t>> m_block_rows;
  std::vector<std::size_t> m_block_counts, m_block_offsets;
  // Exclusive prefix sum of the first `blocks` block counts into m_block_offsets; the total.
  std::size_t block_offsets_from_counts(int blocks);
  std::vector<double> m_permute_scratch;
  std::size_t m_pairs = 0;
};

}  // namespace jamflow
