// FIRE, as in Bitzek et al. (2006), with a semi-implicit Euler MD step.
#include "jamflow/fire.hpp"

#include <algorithm>
#include <cmath>

namespace jamflow {

double max_force_norm(const State& state) {
  double max_sq = 0.0;
  for (std::size_t i = 0; i < state.size(); ++i) {
    max_sq = std::max(max_sq, state.fx[i] * state.fx[i] + state.fz[i] * state.fz[i]);
  }
  return std::sqrt(max_sq);
}

void fire_relax(State& state, VerletList& list, const LinearSpringDashpot& elastic_law,
                const FireParameters& parameters, FireState& fire, std::int64_t max_iterations) {
  const std::size_t n = state.size();
  fire.max_force = max_force_norm(state);
  for (std::int64_t iteration = 0; iteration < max_iterations; ++iteration) {
    if (fire.max_force < parameters.force_tolerance) {
      fire.converged = true;
      break;
    }
    // Power P = F . v decides between accelerating along F and stopping.
    double power = 0.0, v_sq = 0.0, f_sq = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      power += state.fx[i] * state.vx[i] + state.fz[i] * state.vz[i];
      v_sq += state.vx[i] * state.vx[i] + state.vz[i] * state.vz[i];
      f_sq += state.fx[i] * state.fx[i] + state.fz[i] * state.fz[i];
    }
    if (power > 0.0) {
      const double mix = f_sq > 0.0 ? fire.alpha * std::sqrt(v_sq / f_sq) : 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        state.vx[i] = (1.0 - fire.alpha) * state.vx[i] + mix * state.fx[i];
        state.vz[i] = (1.0 - fire.alpha) * state.vz[i] + mix * state.fz[i];
      }
      if (++fire.positive_steps > parameters.n_min) {
        fire.dt = std::min(fire.dt * parameters.f_inc, parameters.dt_max);
        fire.alpha *= parameters.f_alpha;
      }
    } else {
      std::fill(state.vx.begin(), state.vx.end(), 0.0);
      std::fill(state.vz.begin(), state.vz.end(), 0.0);
      fire.dt *= parameters.f_dec;
      fire.alpha = parameters.alpha_start;
      fire.positive_steps = 0;
    }
    for (std::size_t i = 0; i < n; ++i) {
      state.vx[i] += fire.dt * state.fx[i] * state.inv_mass[i];
      state.vz[i] += fire.dt * state.fz[i] * state.inv_mass[i];
      state.x[i] += fire.dt * state.vx[i];
      state.z[i] += fire.dt * state.vz[i];
    }
    if (list.needs_rebuild(state)) list.rebuild(state);
    compute_forces(state, list, elastic_law, 0.0);
    fire.max_force = max_force_norm(state);
    ++fire.iterations;
  }
  if (fire.max_force < parameters.force_tolerance) fire.converged = true;
  if (fire.converged) {
    std::fill(state.vx.begin(), state.vx.end(), 0.0);
    std::fill(state.vz.begin(), state.vz.end(), 0.0);
  }
}

}  // namespace jamflow
