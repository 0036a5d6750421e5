// Cell-list construction of the Verlet list.
#include "jamflow/neighbor_list.hpp"

#include <algorithm>
#include <cmath>

#include "jamflow/units.hpp"

namespace jamflow {

void VerletList::rebuild(State& state) {
  const std::size_t n = state.size();
  for (std::size_t i = 0; i < n; ++i) state.x[i] = state.channel.wrap_x(state.x[i]);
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
