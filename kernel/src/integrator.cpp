// The two velocity-Verlet half-steps (each disk on its own: threads cannot change a result),
// done by the step kernels of the path in use (step_kernels.cpp).
#include "jamflow/integrator.hpp"

#include <vector>

#include "step_kernels.hpp"

namespace jamflow {

namespace {

step_kernels::HalfStepArrays half_step_arrays(State& state, double dt, int threads) {
  step_kernels::HalfStepArrays arrays;
  arrays.n = state.size();
  arrays.x = state.x.data();
  arrays.z = state.z.data();
  arrays.vx = state.vx.data();
  arrays.vz = state.vz.data();
  arrays.fx = state.fx.data();
  arrays.fz = state.fz.data();
  arrays.inv_mass = state.inv_mass.data();
  arrays.dt = dt;
  arrays.threads = threads;
  return arrays;
}

}  // namespace

void integrate_step_one(State& state, double dt, int threads) {
  step_kernels::active().first_half(half_step_arrays(state, dt, threads));
}

bool integrate_step_one(State& state, double dt, const VerletList& list, bool pack_records) {
  const std::size_t n = state.size();
  const int threads = list.threads();
  const auto& row_start = list.row_start();
  if (list.x_reference.size() != n || list.z_reference.size() != n || row_start.size() < 2 || row_start.back() != n) {
    integrate_step_one(state, dt, threads);
    return true;
  }
  // The displacement extremes of each row of cells, as VerletList::needs_rebuild computes them.
  static thread_local std::vector<step_kernels::RowExtremes> extremes;
  extremes.resize(row_start.size() - 1);
  step_kernels::RowArrays rows;
  rows.x0 = list.x_reference.data();
  rows.z0 = list.z_reference.data();
  rows.row_start = row_start.data();
  rows.rows = extremes.size();
  rows.out = extremes.data();
  step_kernels::HalfStepArrays arrays = half_step_arrays(state, dt, threads);
  if (pack_records) arrays.disk_records = step_kernels::disk_record_scratch(n);
  step_kernels::active().first_half_with_rows(arrays, rows);
  static thread_local std::vector<RowDisplacement> displacement;
  displacement.resize(extremes.size());
  for (std::size_t r = 0; r < extremes.size(); ++r) {
    displacement[r].min_dx = extremes[r].min_dx;
    displacement[r].max_dx = extremes[r].max_dx;
    displacement[r].max_dz_squared = extremes[r].max_dz_squared;
    displacement[r].empty = extremes[r].empty;
    displacement[r].not_finite = extremes[r].not_finite;
  }
  return rows_need_rebuild(displacement, list.skin());
}

void integrate_step_two(State& state, double dt, int threads) {
  step_kernels::active().second_half(half_step_arrays(state, dt, threads));
}

}  // namespace jamflow
