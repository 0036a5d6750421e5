// The dynamical state of the mobile disks, stored as a structure of arrays.
#pragma once

#include <cstdint>
#include <vector>

#include "jamflow/channel.hpp"

namespace jamflow {

struct Scene;

struct State {
  Channel channel;
  // Mobile disks only; the plate disks are implicit (integer x at z = +-H/2, never moved).
  std::vector<double> x, z;    // position
  std::vector<double> vx, vz;  // velocity
  std::vector<double> fx, fz;  // total force of the last evaluation (contacts + body force)
  std::vector<double> radius;
  std::vector<double> mass;
  std::vector<double> inv_mass;

  std::size_t size() const { return x.size(); }
  void resize(std::size_t n);
  double total_mass() const;
  double max_radius() const;
};

// Seeded uniform random placement of the scene's N disks (half of diameter 1, half of
// diameter size_ratio, alternating in index order) in the channel, at rest. Overlaps are
// expected: relaxation removes them.
State random_placement(const Scene& scene);

}  // namespace jamflow
