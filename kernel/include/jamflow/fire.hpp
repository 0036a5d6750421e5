// FIRE energy minimisation: the relaxation of the random placement to a mechanically stable
// packing at f = 0.
//
// Why FIRE and not damped dynamics: FIRE (Bitzek, Koskinen, Gaehler, Moseler, Gumbsch,
// PRL 97, 170201 (2006)) reaches the same local minimum of the elastic energy many times
// faster, since it accelerates along the force and adapts its step; its end state is the
// static packing of O'Hern et al. whose pressure defines Pi(phi).
#pragma once

#include <cstdint>

#include "jamflow/forces.hpp"

namespace jamflow {

struct FireParameters {
  double dt_start = 0.05;
  double dt_max = 0.25;
  int n_min = 5;
  double f_inc = 1.1;
  double f_dec = 0.5;
  double alpha_start = 0.1;
  double f_alpha = 0.99;
  double force_tolerance = 1e-9;  // converged when every |F_i| is below this
};

// FIRE's own state between iterations, so a relaxation can pause and resume exactly.
struct FireState {
  double dt = 0.05;
  double alpha = 0.1;
  std::int64_t positive_steps = 0;
  std::int64_t iterations = 0;
  double max_force = 0.0;  // largest |F_i| of the last evaluation
  bool converged = false;
};

// Runs at most `max_iterations` FIRE iterations (each one force evaluation) on `state`, with
// the elastic part of `law` only, and the forces of the current positions in state.fx/fz on
// entry. Stops early on convergence. The velocities are FIRE's own and are zeroed on return
// when converged.
void fire_relax(State& state, VerletList& list, const LinearSpringDashpot& elastic_law,
                const FireParameters& parameters, FireState& fire, std::int64_t max_iterations);

// Largest |F_i| of the forces in state.
double max_force_norm(const State& state);

}  // namespace jamflow
