// Helpers shared by the kernel tests: hand-built states and small scenes.
#pragma once

#include <string>

#include "jamflow/scene.hpp"
#include "jamflow/state.hpp"
#include "jamflow/units.hpp"

namespace jamflow::testing {

// A state of n disks at rest at the origin, in an L x H channel; fill in the positions.
inline State empty_state(std::size_t n, double L, double H) {
  State state;
  state.channel = Channel{L, H};
  state.resize(n);
  return state;
}

inline void set_disk(State& state, std::size_t i, double diameter, double x, double z, double vx = 0, double vz = 0) {
  state.radius[i] = 0.5 * diameter;
  state.mass[i] = disk_mass(diameter);
  state.inv_mass[i] = 1.0 / state.mass[i];
  state.x[i] = x;
  state.z[i] = z;
  state.vx[i] = vx;
  state.vz[i] = vz;
}

inline Scene scene_from(const std::string& json_text) { return parse_scene_text(json_text); }

}  // namespace jamflow::testing
