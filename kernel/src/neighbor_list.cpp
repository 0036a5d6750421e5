// Cell-list construction of the Verlet list.
#include "jamflow/neighbor_list.hpp"

#include <algorithm>
#include <cmath>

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

template <class T>
void permute(std::vector<T>& column, const std::vector<std::uint32_t>& order, std::vector<T>& scratch) {
  scratch.resize(column.size());
  for (std::size_t i = 0; i < column.size(); ++i) scratch[i] = column[order[i]];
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
    std::vector<double> scratch;
    for (auto* column : {&state.x, &state.z, &state.vx, &state.vz, &state.fx, &state.fz, &state.radius, &state.mass,
                         &state.inv_mass}) {
      permute(*column, m_order, scratch);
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
  double max_sq = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = state.x[i] - x_reference[i];
    const double dz = state.z[i] - z_reference[i];
    max_sq = std::max(max_sq, dx * dx + dz * dz);
  }
  // A NaN displacement must also force a rebuild attempt (and then be caught as unstable).
  return !(max_sq <= limit);
}

void VerletList::build_from_reference(const State& state) {
  ++m_builds;
  const std::size_t n = state.size();
  const Channel& channel = state.channel;
  const double max_diameter = 2.0 * state.max_radius();
  const double reach = max_diameter + m_skin;

  // Cells at least `reach` wide; with fewer than three along x every disk is a candidate
  // along x (the minimum image is then taken per pair).
  int cells_x = static_cast<int>(std::floor(channel.L / reach));
  if (cells_x < 3) cells_x = 1;
  const double z_low = -channel.half_height() - reach;
  const double z_span = channel.H + 2.0 * reach;
  int cells_z = std::max(1, static_cast<int>(std::floor(z_span / reach)));
  const double inv_width_x = cells_x / channel.L;
  const double inv_width_z = cells_z / z_span;
  const auto cell_count = static_cast<std::size_t>(cells_x) * static_cast<std::size_t>(cells_z);

  m_cell_of.resize(n);
  m_cell_start.assign(cell_count + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    int cx = static_cast<int>(x_reference[i] * inv_width_x);
    int cz = static_cast<int>((z_reference[i] - z_low) * inv_width_z);
    cx = std::clamp(cx, 0, cells_x - 1);
    cz = std::clamp(cz, 0, cells_z - 1);
    m_cell_of[i] = static_cast<std::uint32_t>(cz * cells_x + cx);
    ++m_cell_start[m_cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < cell_count; ++c) m_cell_start[c + 1] += m_cell_start[c];
  m_cell_members.resize(n);
  {
    std::vector<std::uint32_t> fill(m_cell_start.begin(), m_cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) m_cell_members[fill[m_cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }

  m_row_start.assign(n + 1, 0);
  m_neighbors.clear();
  m_neighbors.reserve(4 * n);
  const int dx_span = cells_x == 1 ? 0 : 1;
  for (std::size_t i = 0; i < n; ++i) {
    const int cx = static_cast<int>(m_cell_of[i] % static_cast<std::uint32_t>(cells_x));
    const int cz = static_cast<int>(m_cell_of[i] / static_cast<std::uint32_t>(cells_x));
    const double xi = x_reference[i];
    const double zi = z_reference[i];
    const double ri = state.radius[i];
    for (int oz = -1; oz <= 1; ++oz) {
      const int nz = cz + oz;
      if (nz < 0 || nz >= cells_z) continue;
      for (int ox = -dx_span; ox <= dx_span; ++ox) {
        const int nx = (cx + ox + cells_x) % cells_x;
        const std::size_t cell = static_cast<std::size_t>(nz) * cells_x + nx;
        for (std::uint32_t k = m_cell_start[cell]; k < m_cell_start[cell + 1]; ++k) {
          const std::uint32_t j = m_cell_members[k];
          if (j <= i) continue;
          const double dx = channel.minimum_image_x(xi - x_reference[j]);
          const double dz = zi - z_reference[j];
          const double cut = ri + state.radius[j] + m_skin;
          if (dx * dx + dz * dz < cut * cut) m_neighbors.push_back(j);
        }
      }
    }
    m_row_start[i + 1] = static_cast<std::uint32_t>(m_neighbors.size());
  }

  m_near_plates.clear();
  const double half_height = channel.half_height();
  for (std::size_t i = 0; i < n; ++i) {
    const double reach_plate = state.radius[i] + 0.5 * k_plate_diameter + m_skin;
    if (std::abs(z_reference[i]) > half_height - reach_plate) m_near_plates.push_back(static_cast<std::uint32_t>(i));
  }
}

}  // namespace jamflow
