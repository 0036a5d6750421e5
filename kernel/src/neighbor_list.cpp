// Cell-list construction of the full Verlet list, with the re-sorting of disks by cell.
#include "jamflow/neighbor_list.hpp"

#include <algorithm>
#include <cmath>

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

}  // namespace

void VerletList::rebuild(State& state) {
  const std::size_t n = state.size();
  for (std::size_t i = 0; i < n; ++i) state.x[i] = state.channel.wrap_x(state.x[i]);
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
  m_cell_start.assign(grid.count() + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    m_cell_of[i] = grid.cell_of(state.x[i], state.z[i]);
    ++m_cell_start[m_cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < grid.count(); ++c) m_cell_start[c + 1] += m_cell_start[c];
  m_order.resize(n);
  bool sorted = true;
  {
    std::vector<std::uint32_t> fill(m_cell_start.begin(), m_cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t to = fill[m_cell_of[i]]++;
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
  build_from_reference(state);
}

bool VerletList::needs_rebuild(const State& state) const {
  const std::size_t n = state.size();
  if (x_reference.size() != n) return true;
  const double limit = 0.25 * m_skin * m_skin;  // (skin/2)^2
  const double* x = state.x.data();
  const double* z = state.z.data();
  const double* x0 = x_reference.data();
  const double* z0 = z_reference.data();
  // A NaN displacement also counts as too far (and is then caught as unstable).
  int too_far = 0;
#pragma omp parallel for num_threads(m_threads) if (m_threads > 1) schedule(static) reduction(| : too_far)
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - x0[i];
    const double dz = z[i] - z0[i];
    too_far |= static_cast<int>(!(dx * dx + dz * dz <= limit));
  }
  return too_far != 0;
}

std::size_t VerletList::block_offsets_from_counts(int blocks) {
  std::size_t total = 0;
  for (int b = 0; b < blocks; ++b) {
    m_block_offsets[static_cast<std::size_t>(b)] = total;
    total += m_block_counts[static_cast<std::size_t>(b)];
  }
  return total;
}

void VerletList::build_from_reference(const State& state) {
  ++m_builds;
  const std::size_t n = state.size();
  const Channel& channel = state.channel;
  const CellGrid grid(channel, 2.0 * state.max_radius() + m_skin);
  const std::size_t cell_count = grid.count();
  const double* xr = x_reference.data();
  const double* zr = z_reference.data();
  const double* radius = state.radius.data();

  m_cell_of.resize(n);
  m_cell_start.assign(cell_count + 1, 0);
  std::uint32_t* cells = m_cell_of.data();
#pragma omp parallel for num_threads(m_threads) if (m_threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) cells[i] = grid.cell_of(xr[i], zr[i]);
  for (std::size_t i = 0; i < n; ++i) ++m_cell_start[cells[i] + 1];
  for (std::size_t c = 0; c < cell_count; ++c) m_cell_start[c + 1] += m_cell_start[c];
  m_cell_members.resize(n);
  {
    std::vector<std::uint32_t> fill(m_cell_start.begin(), m_cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) m_cell_members[fill[m_cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }
  // After a rebuild the disks are in cell order, so a cell's members are the disks
  // cell_start[c] .. cell_start[c + 1] themselves: the candidates are then read contiguously.
  bool in_cell_order = true;
  for (std::size_t i = 0; i < n && in_cell_order; ++i) in_cell_order = m_cell_members[i] == i;

  // Rows are built in contiguous blocks of disks, one per thread, each into its own buffer,
  // then joined in block order: the list does not depend on the number of threads.
  const int blocks = m_threads;
  m_block_rows.resize(static_cast<std::size_t>(blocks));
  m_block_counts.assign(static_cast<std::size_t>(blocks), 0);
  m_block_offsets.assign(static_cast<std::size_t>(blocks), 0);
  m_row_start.assign(n + 1, 0);
  const double half_L = 0.5 * channel.L;
  const double L = channel.L;
  const double skin = m_skin;
  const int cells_x = grid.cells_x;
  const int cells_z = grid.cells_z;
  const std::uint32_t* cell_start = m_cell_start.data();
  const std::uint32_t* members = m_cell_members.data();
  const std::uint32_t* cell_of = m_cell_of.data();
  std::uint32_t* row_start = m_row_start.data();
#pragma omp parallel num_threads(blocks) if (blocks > 1)
  {
    const int block = blocks > 1 ? omp_get_thread_num() : 0;
    const std::size_t begin = n * static_cast<std::size_t>(block) / static_cast<std::size_t>(blocks);
    const std::size_t end = n * static_cast<std::size_t>(block + 1) / static_cast<std::size_t>(blocks);
    std::vector<std::uint32_t>& rows = m_block_rows[static_cast<std::size_t>(block)];
    rows.resize(std::max<std::size_t>(rows.size(), 64));
    std::vector<std::uint8_t> reached(64);
    std::size_t count = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const int cx = static_cast<int>(cell_of[i] % static_cast<std::uint32_t>(cells_x));
      const int cz = static_cast<int>(cell_of[i] / static_cast<std::uint32_t>(cells_x));
      const double xi = xr[i];
      const double zi = zr[i];
      const double ri = radius[i];
      // The three cells of a row around cx, as at most two ranges of members (cells are
      // numbered along x, so adjacent cells are adjacent ranges; a row of three or fewer
      // cells is taken whole).
      for (int oz = -1; oz <= 1; ++oz) {
        const int nz = cz + oz;
        if (nz < 0 || nz >= cells_z) continue;
        const std::size_t row = static_cast<std::size_t>(nz) * static_cast<std::size_t>(cells_x);
        std::size_t ranges[2][2];
        int range_count = 1;
        if (cells_x <= 3) {
          ranges[0][0] = row;
          ranges[0][1] = row + static_cast<std::size_t>(cells_x);
        } else if (cx == 0) {
          ranges[0][0] = row + static_cast<std::size_t>(cells_x) - 1;
          ranges[0][1] = row + static_cast<std::size_t>(cells_x);
          ranges[1][0] = row;
          ranges[1][1] = row + 2;
          range_count = 2;
        } else if (cx == cells_x - 1) {
          ranges[0][0] = row + static_cast<std::size_t>(cx) - 1;
          ranges[0][1] = row + static_cast<std::size_t>(cx) + 1;
          ranges[1][0] = row;
          ranges[1][1] = row + 1;
          range_count = 2;
        } else {
          ranges[0][0] = row + static_cast<std::size_t>(cx) - 1;
          ranges[0][1] = row + static_cast<std::size_t>(cx) + 2;
        }
        for (int r = 0; r < range_count; ++r) {
          const std::uint32_t first = cell_start[ranges[r][0]];
          const std::uint32_t last = cell_start[ranges[r][1]];
          if (rows.size() < count + (last - first)) rows.resize(2 * (count + (last - first)));
          std::uint32_t* out = rows.data();
          if (in_cell_order) {
            // The reach test vectorised over contiguous candidates, then a branch-free append.
            if (reached.size() < last - first) reached.resize(2 * (last - first));
            std::uint8_t* in_reach = reached.data();
#pragma omp simd
            for (std::uint32_t j = first; j < last; ++j) {
              double dx = xi - xr[j];
              dx = dx > half_L ? dx - L : (dx < -half_L ? dx + L : dx);
              const double dz = zi - zr[j];
              const double cut = (ri + radius[j]) + skin;
              in_reach[j - first] = static_cast<std::uint8_t>((dx * dx + dz * dz < cut * cut) & (j != i));
            }
            for (std::uint32_t j = first; j < last; ++j) {
              out[count] = j;
              count += in_reach[j - first];
            }
            continue;
          }
          // Branch-free append: every candidate is written, the count advances when it is in
          // reach (and is not i itself).
          for (std::uint32_t k = first; k < last; ++k) {
            const std::uint32_t j = members[k];
            double dx = xi - xr[j];
            dx = dx > half_L ? dx - L : (dx < -half_L ? dx + L : dx);
            const double dz = zi - zr[j];
            const double cut = (ri + radius[j]) + skin;  // symmetric in i and j, bit for bit
            out[count] = j;
            count += static_cast<std::size_t>((dx * dx + dz * dz < cut * cut) & (j != i));
          }
        }
      }
      row_start[i + 1] = static_cast<std::uint32_t>(count);  // block-local until joined below
    }
    m_block_counts[static_cast<std::size_t>(block)] = count;
#pragma omp barrier
#pragma omp single
    {
      const std::size_t total = block_offsets_from_counts(blocks);
      m_neighbors.resize(total);
      m_pair_of.resize(total);
    }
    const std::size_t offset = m_block_offsets[static_cast<std::size_t>(block)];
    std::copy(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(count), m_neighbors.begin() + static_cast<std::ptrdiff_t>(offset));
    for (std::size_t i = begin; i < end; ++i) row_start[i + 1] += static_cast<std::uint32_t>(offset);
    const std::uint32_t* neighbors = m_neighbors.data();
    // The half list: the entries with j > i, in list order; every entry of the full list
    // names its pair there (with k_mirror set when it is the (j, i) entry of the pair).
    std::size_t upper = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t row_begin = i == begin ? static_cast<std::uint32_t>(offset) : row_start[i];
      for (std::uint32_t e = row_begin; e < row_start[i + 1]; ++e) upper += neighbors[e] > i;
    }
    m_block_counts[static_cast<std::size_t>(block)] = upper;
#pragma omp barrier
#pragma omp single
    {
      const std::size_t total = block_offsets_from_counts(blocks);
      // One slot of slack per block: the branch-free fill below writes past its last pair.
      m_half_first.resize(total + static_cast<std::size_t>(blocks));
      m_half_second.resize(total + static_cast<std::size_t>(blocks));
      m_entry_of_first.resize(total + static_cast<std::size_t>(blocks));
      m_entry_of_second.resize(total + static_cast<std::size_t>(blocks));
      m_pairs = total;
    }
    std::uint32_t h = static_cast<std::uint32_t>(m_block_offsets[static_cast<std::size_t>(block)]);
    const std::uint32_t block_end = static_cast<std::uint32_t>(m_block_offsets[static_cast<std::size_t>(block)] + upper);
    for (std::size_t i = begin; i < end; ++i) {
      for (std::uint32_t e = row_start[i]; e < row_start[i + 1]; ++e) {
        // Written for every entry, kept (h advances) for j > i; pair_of of the (j, i)
        // entries is overwritten below. Past its last pair a block writes its own slack slot.
        const std::uint32_t j = neighbors[e];
        const std::uint32_t slot = h < block_end ? h : static_cast<std::uint32_t>(m_pairs + static_cast<std::size_t>(block));
        m_half_first[slot] = static_cast<std::uint32_t>(i);
        m_half_second[slot] = j;
        m_entry_of_first[slot] = e;
        m_pair_of[e] = h;
        h += static_cast<std::uint32_t>(j > i);
      }
    }
#pragma omp barrier
    for (std::size_t i = begin; i < end; ++i) {
      for (std::uint32_t e = row_start[i]; e < row_start[i + 1]; ++e) {
        const std::uint32_t j = neighbors[e];
        if (j > i) continue;
        // The reach test is symmetric in i and j, so row j holds i exactly once; the scan
        // has no early exit (a fixed trip count predicts better than a search).
        std::uint32_t mirror = row_start[j];
        for (std::uint32_t m = row_start[j]; m < row_start[j + 1]; ++m) mirror = neighbors[m] == i ? m : mirror;
        m_pair_of[e] = m_pair_of[mirror] | k_mirror;
        m_entry_of_second[m_pair_of[mirror]] = e;
      }
    }
  }
  m_half_first.resize(m_pairs);
  m_half_second.resize(m_pairs);
  m_entry_of_first.resize(m_pairs);
  m_entry_of_second.resize(m_pairs);

  m_near_plates.clear();
  const double half_height = channel.half_height();
  for (std::size_t i = 0; i < n; ++i) {
    const double reach_plate = radius[i] + 0.5 * k_plate_diameter + m_skin;
    if (std::abs(zr[i]) > half_height - reach_plate) m_near_plates.push_back(static_cast<std::uint32_t>(i));
  }
}

}  // namespace jamflow
