// The two velocity-Verlet half-steps.
#include "jamflow/integrator.hpp"

namespace jamflow {

void integrate_step_one(State& state, double dt) {
  const std::size_t n = state.size();
  const double half_dt = 0.5 * dt;
  for (std::size_t i = 0; i < n; ++i) {
    state.vx[i] += half_dt * state.fx[i] * state.inv_mass[i];
    state.vz[i] += half_dt * state.fz[i] * state.inv_mass[i];
    state.x[i] += dt * state.vx[i];
    state.z[i] += dt * state.vz[i];
  }
}

void integrate_step_two(State& state, double dt) {
  const std::size_t n = state.size();
  const double half_dt = 0.5 * dt;
  for (std::size_t i = 0; i < n; ++i) {
    state.vx[i] += half_dt * state.fx[i] * state.inv_mass[i];
    state.vz[i] += half_dt * state.fz[i] * state.inv_mass[i];
  }
}

}  // namespace jamflow
