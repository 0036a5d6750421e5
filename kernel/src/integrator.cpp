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
