// The two velocity-Verlet half-steps (each disk on its own: threads cannot change a result).
#include "jamflow/integrator.hpp"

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
  if (list.x_reference.size() != n || list.z_reference.size() != n) {
    integrate_step_one(state, dt, threads);
    return true;
  }
  const double half_dt = 0.5 * dt;
  const double limit = 0.25 * list.skin() * list.skin();  // exactly VerletList::needs_rebuild's
  double* x = state.x.data();
  double* z = state.z.data();
  double* vx = state.vx.data();
  double* vz = state.vz.data();
  const double* fx = state.fx.data();
  const double* fz = state.fz.data();
  const double* inv_mass = state.inv_mass.data();
  const double* x0 = list.x_reference.data();
  const double* z0 = list.z_reference.data();
  // As VerletList::needs_rebuild: a NaN displacement also counts as too far.
  int too_far = 0;
#pragma omp parallel for simd num_threads(threads) if (threads > 1) schedule(static) reduction(| : too_far)
  for (std::size_t i = 0; i < n; ++i) {
    vx[i] += half_dt * fx[i] * inv_mass[i];
    vz[i] += half_dt * fz[i] * inv_mass[i];
    x[i] += dt * vx[i];
    z[i] += dt * vz[i];
    const double dx = x[i] - x0[i];
    const double dz = z[i] - z0[i];
    too_far |= static_cast<int>(!(dx * dx + dz * dz <= limit));
  }
  return too_far != 0;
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
