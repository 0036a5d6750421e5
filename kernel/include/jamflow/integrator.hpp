// Velocity-Verlet time stepping, written as two half-steps around the force evaluation.
#pragma once

#include "jamflow/forces.hpp"

namespace jamflow {

// First half: v(n+1/2) = v(n) + dt F(n) / 2m, then x(n+1) = x(n) + dt v(n+1/2).
void integrate_step_one(State& state, double dt, int threads = 1);
// The first half on list.threads() threads, with list.needs_rebuild(state) of the moved state
// computed in the same pass (its return value). pack_records: also write the force pass's disk
// records of the moved state in that pass (compute_forces_and_kick's records_packed).
bool integrate_step_one(State& state, double dt, const VerletList& list, bool pack_records = false);
// Second half: v(n+1) = v(n+1/2) + dt F(n+1) / 2m.
void integrate_step_two(State& state, double dt, int threads = 1);

// One full step. The forces F(n+1) are evaluated between the halves, so the dashpot sees the
// half-step velocities v(n+1/2): this is what LAMMPS's fix nve does, and what makes our forces
// agree with LAMMPS's at round-off. The list is rebuilt first when the displacements since
// its build no longer prove it complete (rows_need_rebuild: motion common to a row of cells,
// such as a rigid plug's, does not count). Runs on list.threads() threads, with the same result on any number.
template <class Observer = NoObserver>
PlateTally velocity_verlet_step(State& state, VerletList& list, const LinearSpringDashpot& law, double body_force,
                                double dt, Observer&& observer = Observer{}) {
  if constexpr (!std::decay_t<Observer>::k_active) {
    // The first half-step writes the force pass's disk records too, unless a rebuild (which
    // permutes the disks) follows it; observers need v(n+1/2), so they take the unfused path.
    const bool rebuild = integrate_step_one(state, dt, list, true);
    if (rebuild) list.rebuild(state);
    return compute_forces_and_kick(state, list, law, body_force, dt, !rebuild);
  } else {
    if (integrate_step_one(state, dt, list)) list.rebuild(state);
    const PlateTally tally = compute_forces(state, list, law, body_force, observer);
    integrate_step_two(state, dt, list.threads());
    return tally;
  }
}

}  // namespace jamflow
