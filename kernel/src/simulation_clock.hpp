// The wall clock of a run's rate figures (result's wall_seconds, progress's particle_steps_per_s),
// shared by the files of the Simulation; internal to the kernel.
#pragma once

#include <chrono>

namespace jamflow {

using SimulationClock = std::chrono::steady_clock;

inline double seconds_since(SimulationClock::time_point start) {
  return std::chrono::duration<double>(SimulationClock::now() - start).count();
}

}  // namespace jamflow
