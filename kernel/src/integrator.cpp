// The two velocity-Verlet half-steps (each disk on its own: threads cannot change a result).
#include "jamflow/integrator.hpp"

#include <limits>
#include <vector>

namespace jamflow {

void integrate_step_one(State& state, double dt, int threads) {
  const std::size_t n = state.size();
  const double half_dt = 0.5 * dt;
  double* x = state.x.data();
  double* z = state.z.data();
  double* vx = state.vx.data();
  double* vz = state.vz.data();
  const double* fx = state.fx.data();
  const double* fz = state.fz.data();
  const double* inv_mass = state.inv_mass.data();
#pragma omp parallel for simd num_threads(threads) if (threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
    x[i] += dt * vx[i];
    z[i] += dt * vz[i];
  }
}

bool integrate_step_one(State& state, double dt, const VerletList& list) {
  const std::size_t n = state.size();
  const int threads = list.threads();
  const auto& row_start = list.row_start();
  if (list.x_reference.size() != n || list.z_reference.size() != n || row_start.size() < 2 || row_start.back() != n) {
    integrate_step_one(state, dt, threads);
    return true;
  }
  const double half_dt = 0.5 * dt;
  double* x = state.x.data();
  double* z = state.z.data();
  double* vx = state.vx.data();
  double* vz = state.vz.data();
  const double* fx = state.fx.data();
  const double* fz = state.fz.data();
  const double* inv_mass = state.inv_mass.data();
  const double* x0 = list.x_reference.data();
  const double* z0 = list.z_reference.data();
  // The displacement extremes of each row of cells, as VerletList::needs_rebuild computes them
  // (minima and maxima are exact in any order, so threads cannot change them).
  std::vector<RowDisplacement> rows(row_start.size() - 1);
  const std::size_t row_count = rows.size();
#pragma omp parallel for num_threads(threads) if (threads > 1) schedule(static)
  for (std::size_t r = 0; r < row_count; ++r) {
    const std::size_t begin = row_start[r];
    const std::size_t end = row_start[r + 1];
    double low = std::numeric_limits<double>::infinity();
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
      not_finite |= static_cast<int>(!(dx * dx + dz * dz < std::numeric_limits<double>::max()));
    }
    rows[r].empty = begin == end;
    rows[r].min_dx = low;
    rows[r].max_dx = high;
    rows[r].max_dz_squared = dz_max;
    rows[r].not_finite = not_finite != 0;
  }
  return rows_need_rebuild(rows, list.skin());
}

void integrate_step_two(State& state, double dt, int threads) {
  const std::size_t n = state.size();
  const double half_dt = 0.5 * dt;
  double* vx = state.vx.data();
  double* vz = state.vz.data();
  const double* fx = state.fx.data();
  const double* fz = state.fz.data();
  const double* inv_mass = state.inv_mass.data();
#pragma omp parallel for simd num_threads(threads) if (threads > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
  }
}

}  // namespace jamflow
