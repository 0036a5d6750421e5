// Cell-list construction of the half Verlet list and its slot layout, the re-sorting of disks
// by cell, and the rebuild criterion.
#include "jamflow/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <omp.h>

#include "jamflow/units.hpp"

namespace jamflow {

namespace {

// The cell grid of a build: cells at least `reach` wide along x (one cell when fewer than
// three fit, every disk then being a candidate along x) and along z over the plates' span
// plus a margin; cells numbered row by row along x, rows up in z.
struct CellGrid {
  int cells_x = 1, cells_z = 1;
  double inv_width_x = 0, inv_width_z = 0, z_low = 0;

  CellGrid(const Channel& channel, double reach) {
    cells_x = static_cast<int>(std::floor(channel.L / reach));
    if (cells_x < 3) cells_x = 1;
    z_low = -channel.half_height() - reach;
    const double z_span = channel.H + 2.0 * reach;
    cells_z = std::max(1, static_cast<int>(std::floor(z_span / reach)));
    inv_width_x = cells_x / channel.L;
    inv_width_z = cells_z / z_span;
  }
  std::size_t count() const { return static_cast<std::size_t>(cells_x) * static_cast<std::size_t>(cells_z); }
  std::uint32_t cell_of(double x, double z) const {
    const int cx = std::clamp(static_cast<int>(x * inv_width_x), 0, cells_x - 1);
    const int cz = std::clamp(static_cast<int>((z - z_low) * inv_width_z), 0, cells_z - 1);
    return static_cast<std::uint32_t>(cz * cells_x + cx);
  }
};

void permute(std::vector<double>& column, const std::vector<std::uint32_t>& order, std::vector<double>& scratch,
             int threads) {
  const std::size_t n = column.size();
  scratch.resize(n);
  const double* from = column.data();
  double* to = scratch.data();
  const std::uint32_t* source = order.data();
#pragma omp parallel for num_threads(threads) if (threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) to[i] = from[source[i]];
  column.swap(scratch);
}

// Ranges of member positions [begin, end) a disk is tested against: at most four.
struct CandidateRanges {
  std::uint32_t begin[4]{}, end[4]{};
  int count = 0;
  void add(std::uint32_t b, std::uint32_t e) {
    if (b < e) {
      begin[count] = b;
      end[count] = e;
      ++count;
    }
  }
};

}  // namespace

bool rows_need_rebuild(const std::vector<RowDisplacement>& rows, double skin) {
  const double limit = skin * (1.0 - 1e-9);
  double previous_deviation = 0, previous_shift = 0;
  bool previous_present = false;
  for (const RowDisplacement& row : rows) {
    if (row.not_finite) return true;
    if (row.empty) {
      previous_present = false;
      continue;
    }
    const double half_range = 0.5 * (row.max_dx - row.min_dx);
    const double deviation = std::sqrt(half_range * half_range + row.max_dz_squared);
    const double shift = 0.5 * (row.min_dx + row.max_dx);
    if (!(2.0 * deviation < limit)) return true;
    if (previous_present && !(deviation + previous_deviation + std::abs(shift - previous_shift) < limit)) return true;
    previous_deviation = deviation;
    previous_shift = shift;
    previous_present = true;
  }
  return false;
}

void VerletList::rebuild(State& state) {
  const std::size_t n = state.size();
  double* x = state.x.data();
  const Channel channel = state.channel;
#pragma omp parallel for num_threads(m_threads) if (m_threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) x[i] = channel.wrap_x(x[i]);
  // Disks are re-sorted by cell (stable, so the order is a function of the positions and the
  // previous order only): neighbours then sit close in memory, and a cell's members are a
  // contiguous index range. The first build of a list keeps the caller's order.
  if (x_reference.size() != n) {
    m_order.clear();
    x_reference = state.x;
    z_reference = state.z;
    build_from_reference(state);
    return;
  }
  const CellGrid grid(state.channel, 2.0 * state.max_radius() + m_skin);
  m_cell_of.resize(n);
  std::uint32_t* cells = m_cell_of.data();
  const double* z = state.z.data();
#pragma omp parallel for num_threads(m_threads) if (m_threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) cells[i] = grid.cell_of(x[i], z[i]);
  m_cell_start.assign(grid.count() + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++m_cell_start[cells[i] + 1];
  for (std::size_t c = 0; c < grid.count(); ++c) m_cell_start[c + 1] += m_cell_start[c];
  m_order.resize(n);
  bool sorted = true;
  {
    std::vector<std::uint32_t> fill(m_cell_start.begin(), m_cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t to = fill[cells[i]]++;
      m_order[to] = static_cast<std::uint32_t>(i);
      sorted = sorted && to == i;
    }
  }
  if (sorted) {
    m_order.clear();
  } else {
    for (auto* column : {&state.x, &state.z, &state.vx, &state.vz, &state.fx, &state.fz, &state.radius, &state.mass,
                         &state.inv_mass}) {
      permute(*column, m_order, m_permute_scratch, m_threads);
    }
  }
  x_reference = state.x;
  z_reference = state.z;
  // The disks are now in cell order: cell c holds disks cell_start[c] .. cell_start[c + 1].
  const std::size_t cell_count = grid.count();
  for (std::size_t c = 0; c < cell_count; ++c) {
    std::fill(m_cell_of.begin() + m_cell_start[c], m_cell_of.begin() + m_cell_start[c + 1],
              static_cast<std::uint32_t>(c));
  }
  ++m_builds;
  build_pairs(state, true);
}

bool VerletList::needs_rebuild(const State& state) const {
  const std::size_t n = state.size();
  if (x_reference.size() != n || m_row_start.size() < 2 || m_row_start.back() != n) return true;
  std::vector<RowDisplacement> rows(m_row_start.size() - 1);
  for (std::size_t r = 0; r + 1 < m_row_start.size(); ++r) {
    RowDisplacement& row = rows[r];
    double low = std::numeric_limits<double>::infinity(), high = -low, dz_max = 0;
    int not_finite = 0;
    for (std::uint32_t i = m_row_start[r]; i < m_row_start[r + 1]; ++i) {
      const double dx = state.x[i] - x_reference[i];
      const double dz = state.z[i] - z_reference[i];
      low = low < dx ? low : dx;
      high = high > dx ? high : dx;
      dz_max = dz_max > dz * dz ? dz_max : dz * dz;
      not_finite |= static_cast<int>(!(dx * dx + dz * dz < std::numeric_limits<double>::max()));
    }
    row.empty = m_row_start[r] == m_row_start[r + 1];
    row.min_dx = low;
    row.max_dx = high;
    row.max_dz_squared = dz_max;
    row.not_finite = not_finite != 0;
  }
  return rows_need_rebuild(rows, m_skin);
}

void VerletList::build_from_reference(const State& state) {
  ++m_builds;
  const std::size_t n = state.size();
  const CellGrid grid(state.channel, 2.0 * state.max_radius() + m_skin);
  const std::size_t cell_count = grid.count();
  const double* xr = x_reference.data();
  const double* zr = z_reference.data();

  m_cell_of.resize(n);
  m_cell_start.assign(cell_count + 1, 0);
  std::uint32_t* cells = m_cell_of.data();
#pragma omp parallel for num_threads(m_threads) if (m_threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) cells[i] = grid.cell_of(xr[i], zr[i]);
  for (std::size_t i = 0; i < n; ++i) ++m_cell_start[cells[i] + 1];
  for (std::size_t c = 0; c < cell_count; ++c) m_cell_start[c + 1] += m_cell_start[c];
  m_cell_members.resize(n);
  m_member_position.resize(n);
  {
    std::vector<std::uint32_t> fill(m_cell_start.begin(), m_cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t position = fill[m_cell_of[i]]++;
      m_cell_members[position] = static_cast<std::uint32_t>(i);
      m_member_position[i] = position;
    }
  }
  bool in_cell_order = true;
  for (std::size_t i = 0; i < n && in_cell_order; ++i) in_cell_order = m_cell_members[i] == i;
  build_pairs(state, in_cell_order);
}

void VerletList::build_pairs(const State& state, bool in_cell_order) {
  const std::size_t n = state.size();
  const Channel& channel = state.channel;
  const CellGrid grid(channel, 2.0 * state.max_radius() + m_skin);
  const double* xr = x_reference.data();
  const double* zr = z_reference.data();
  const double* radius = state.radius.data();
  const std::uint32_t* cells = m_cell_of.data();
  // After a rebuild the disks are in cell order: a row of cells is then a contiguous range of
  // disks, which is what the rebuild criterion's rows need; otherwise all disks are one row.
  if (in_cell_order) {
    m_row_start.resize(static_cast<std::size_t>(grid.cells_z) + 1);
    for (int r = 0; r <= grid.cells_z; ++r) {
      m_row_start[static_cast<std::size_t>(r)] =
          m_cell_start[static_cast<std::size_t>(r) * static_cast<std::size_t>(grid.cells_x)];
    }
  } else {
    m_row_start = {0, static_cast<std::uint32_t>(n)};
  }

  // Pairs, each once: disk i against the members after it in its own cell, the next cell along
  // x and the three cells of the row above (a half stencil; with one cell per row, the row
  // above whole). Blocks of disks, one per thread, each into its own buffer, joined in block
  // order: the list does not depend on the number of threads.
  const int blocks = m_threads;
  m_block_pairs.resize(static_cast<std::size_t>(blocks));
  m_first_count.assign(n, 0);
  const double half_L = 0.5 * channel.L;
  const double L = channel.L;
  const double skin = m_skin;
  const int cells_x = grid.cells_x;
  const int cells_z = grid.cells_z;
  const std::uint32_t* cell_start = m_cell_start.data();
  const std::uint32_t* members = m_cell_members.data();
  const std::uint32_t* position_of = m_member_position.data();
  std::uint32_t* first_count = m_first_count.data();
#pragma omp parallel num_threads(blocks) if (blocks > 1)
  // A team smaller than asked for (a thread limit, a nested region) takes several blocks each.
  for (int block = omp_get_thread_num(); block < blocks; block += omp_get_num_threads()) {
    const std::size_t begin = n * static_cast<std::size_t>(block) / static_cast<std::size_t>(blocks);
    const std::size_t end = n * static_cast<std::size_t>(block + 1) / static_cast<std::size_t>(blocks);
    std::vector<std::uint32_t>& seconds = m_block_pairs[static_cast<std::size_t>(block)];
    seconds.resize(std::max<std::size_t>(seconds.size(), 64));
    std::size_t count = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t cell = cells[i];
      const int cx = static_cast<int>(cell % static_cast<std::uint32_t>(cells_x));
      const int cz = static_cast<int>(cell / static_cast<std::uint32_t>(cells_x));
      const std::uint32_t row = static_cast<std::uint32_t>(cz) * static_cast<std::uint32_t>(cells_x);
      CandidateRanges ranges;
      const std::uint32_t own_position = in_cell_order ? static_cast<std::uint32_t>(i) : position_of[i];
      ranges.add(own_position + 1, cell_start[cell + 1]);
      if (cells_x >= 3) {
        const std::uint32_t right = row + static_cast<std::uint32_t>(cx + 1 == cells_x ? 0 : cx + 1);
        ranges.add(cell_start[right], cell_start[right + 1]);
      }
      if (cz + 1 < cells_z) {
        const std::uint32_t above = row + static_cast<std::uint32_t>(cells_x);
        if (cells_x < 3) {
          ranges.add(cell_start[above], cell_start[above + 1]);
        } else if (cx == 0) {
          ranges.add(cell_start[above], cell_start[above + 2]);
          ranges.add(cell_start[above + static_cast<std::uint32_t>(cells_x) - 1],
                     cell_start[above + static_cast<std::uint32_t>(cells_x)]);
        } else if (cx == cells_x - 1) {
          ranges.add(cell_start[above], cell_start[above + 1]);
          ranges.add(cell_start[above + static_cast<std::uint32_t>(cx) - 1],
                     cell_start[above + static_cast<std::uint32_t>(cx) + 1]);
        } else {
          ranges.add(cell_start[above + static_cast<std::uint32_t>(cx) - 1],
                     cell_start[above + static_cast<std::uint32_t>(cx) + 2]);
        }
      }
      std::size_t candidates = 0;
      for (int r = 0; r < ranges.count; ++r) candidates += ranges.end[r] - ranges.begin[r];
      if (seconds.size() < count + candidates) seconds.resize(2 * (count + candidates));
      std::uint32_t* out = seconds.data();
      const std::size_t before = count;
      const double xi = xr[i];
      const double zi = zr[i];
      const double ri = radius[i];
      for (int r = 0; r < ranges.count; ++r) {
        // Branch-free append: every candidate is written, the count advances when in reach.
        for (std::uint32_t k = ranges.begin[r]; k < ranges.end[r]; ++k) {
          const std::uint32_t j = in_cell_order ? k : members[k];
          double dx = xi - xr[j];
          dx = dx > half_L ? dx - L : (dx < -half_L ? dx + L : dx);
          const double dz = zi - zr[j];
          const double cut = (ri + radius[j]) + skin;
          out[count] = j;
          count += static_cast<std::size_t>(dx * dx + dz * dz < cut * cut);
        }
      }
      first_count[i] = static_cast<std::uint32_t>(count - before);
    }
    seconds.resize(count);  // the capacity stays for the next build
  }
  std::vector<std::size_t> block_offset(static_cast<std::size_t>(blocks) + 1, 0);
  for (int b = 0; b < blocks; ++b) {
    block_offset[static_cast<std::size_t>(b) + 1] =
        block_offset[static_cast<std::size_t>(b)] + m_block_pairs[static_cast<std::size_t>(b)].size();
  }
  const std::size_t total = block_offset.back();
  m_pair_first.resize(total);
  m_pair_second.resize(total);
  m_pair_contact.resize(total);
  // Slots: disk i has first_count[i] + second_count[i] of them in its chunk's lane.
  m_second_count.assign(n, 0);
  const std::size_t chunks = (n + k_chunk - 1) / k_chunk;
  m_chunk_offset.resize(chunks + 1);
  m_chunk_width.resize(chunks);
  const auto slot = [&](std::size_t disk, std::uint32_t index) {
    return m_chunk_offset[disk / k_chunk] + k_chunk * index + static_cast<std::uint32_t>(disk % k_chunk);
  };
  const auto block_range = [&](int block) {
    return std::pair{n * static_cast<std::size_t>(block) / static_cast<std::size_t>(blocks),
                     n * static_cast<std::size_t>(block + 1) / static_cast<std::size_t>(blocks)};
  };
#pragma omp parallel num_threads(blocks) if (blocks > 1)
  {
    // Each block joins its own pairs at its offset (the same blocks as the scan).
    for (int block = omp_get_thread_num(); block < blocks; block += omp_get_num_threads()) {
      const auto [begin, end] = block_range(block);
      const auto& seconds = m_block_pairs[static_cast<std::size_t>(block)];
      const std::size_t offset = block_offset[static_cast<std::size_t>(block)];
      std::copy(seconds.begin(), seconds.end(), m_pair_second.begin() + static_cast<std::ptrdiff_t>(offset));
      std::size_t p = offset;
      for (std::size_t i = begin; i < end; ++i) {
        for (std::uint32_t k = 0; k < first_count[i]; ++k, ++p) {
          m_pair_first[p] = static_cast<std::uint32_t>(i);
          m_pair_contact[p] = radius[i] + radius[m_pair_second[p]];
        }
      }
    }
#pragma omp barrier
#pragma omp single
    {
      for (const std::uint32_t j : m_pair_second) ++m_second_count[j];
    }
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      std::uint32_t width = 0;
      for (std::size_t i = c * k_chunk; i < std::min(n, (c + 1) * k_chunk); ++i) {
        width = std::max(width, first_count[i] + m_second_count[i]);
      }
      m_chunk_width[c] = width;
    }
#pragma omp single
    {
      std::size_t slots = 0;
      for (std::size_t c = 0; c < chunks; ++c) {
        m_chunk_offset[c] = static_cast<std::uint32_t>(slots);
        slots += static_cast<std::size_t>(m_chunk_width[c]) * k_chunk;
      }
      m_chunk_offset[chunks] = static_cast<std::uint32_t>(slots);
      m_slot_pair.assign(slots, static_cast<std::uint32_t>(total));  // padding names the zero entry
    }
    // A disk's first slots hold its own pairs, in order.
    for (int block = omp_get_thread_num(); block < blocks; block += omp_get_num_threads()) {
      const auto [begin, end] = block_range(block);
      std::size_t p = block_offset[static_cast<std::size_t>(block)];
      for (std::size_t i = begin; i < end; ++i) {
        for (std::uint32_t k = 0; k < first_count[i]; ++k, ++p) m_slot_pair[slot(i, k)] = static_cast<std::uint32_t>(p);
      }
    }
  }
  // Then the pairs that name it second, in pair order.
  m_second_cursor.assign(m_first_count.begin(), m_first_count.end());
  for (std::size_t p = 0; p < total; ++p) {
    const std::uint32_t j = m_pair_second[p];
    m_slot_pair[slot(j, m_second_cursor[j]++)] = static_cast<std::uint32_t>(p) | k_second;
  }
  m_pair_force_records.assign(2 * (total + 1), 0.0);

  m_near_plates.clear();
  const double half_height = channel.half_height();
  for (std::size_t i = 0; i < n; ++i) {
    const double reach_plate = radius[i] + 0.5 * k_plate_diameter + m_skin;
    if (std::abs(zr[i]) > half_height - reach_plate) {
      m_near_plates.push_back(static_cast<std::uint32_t>(i));
    }
  }
  // near_plates() is in index order, so each chunk's near disks are a contiguous range of it.
  m_chunk_near_begin.assign(chunks + 1, 0);
  for (const std::uint32_t i : m_near_plates) ++m_chunk_near_begin[i / k_chunk + 1];
  for (std::size_t c = 0; c < chunks; ++c) m_chunk_near_begin[c + 1] += m_chunk_near_begin[c];
}

}  // namespace jamflow
