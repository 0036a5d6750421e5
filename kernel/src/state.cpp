// State storage and the seeded initial placement.
#include "jamflow/state.hpp"

#include <algorithm>
#include <numeric>
#include <random>

#include "jamflow/scene.hpp"
#include "jamflow/units.hpp"

namespace jamflow {

void State::resize(std::size_t n) {
  for (auto* column : {&x, &z, &vx, &vz, &fx, &fz, &radius, &mass, &inv_mass}) column->assign(n, 0.0);
}

double State::total_mass() const { return std::accumulate(mass.begin(), mass.end(), 0.0); }

double State::max_radius() const { return radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end()); }

namespace {
// Uniform in [0, 1) from the top 53 bits: the same numbers from every standard library,
// unlike std::uniform_real_distribution.
double unit_uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

State random_placement(const Scene& scene) {
  State state;
  state.channel = Channel{static_cast<double>(scene.L), scene.H};
  const auto n = static_cast<std::size_t>(particle_count(scene));
  state.resize(n);
  std::mt19937_64 rng(scene.seed);
  const double half_height = state.channel.half_height();
  for (std::size_t i = 0; i < n; ++i) {
    const double diameter = (i % 2 == 0) ? 1.0 : scene.size_ratio;
    state.radius[i] = 0.5 * diameter;
    state.mass[i] = disk_mass(diameter);
    state.inv_mass[i] = 1.0 / state.mass[i];
    // Centres stay off the plate lines by the plate radius, so no disk starts inside a plate.
    const double z_room = std::max(0.0, half_height - 0.5 * k_plate_diameter);
    state.x[i] = unit_uniform(rng) * state.channel.L;
    state.z[i] = (2.0 * unit_uniform(rng) - 1.0) * z_room;
  }
  return state;
}

}  // namespace jamflow
