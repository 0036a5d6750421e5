// Without damping the dynamics conserves energy: bounded error, no secular drift.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "jamflow/fire.hpp"
#include "jamflow/integrator.hpp"
#include "jamflow/observables.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

TEST(Energy, UndampedDensePackingHasNoSecularDrift) {
  const Scene scene = testing::scene_from(R"({"phi0": 0.86, "H": 10, "L": 10, "f": 0, "eta": 0, "seed": 5})");
  State state = random_placement(scene);
  VerletList list(0.3);
  list.rebuild(state);
  const LinearSpringDashpot law{1.0, 0.0};
  compute_forces(state, list, law, 0.0);
  FireState fire;
  fire_relax(state, list, law, FireParameters{}, fire, 20000);
  // Thermal kick: speeds of about 0.01 d0 sqrt(k/m0), so contacts open and close.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> gauss(0.0, 0.01);
  for (std::size_t i = 0; i < state.size(); ++i) {
    state.vx[i] = gauss(rng);
    state.vz[i] = gauss(rng);
  }
  compute_forces(state, list, law, 0.0);
  auto total_energy = [&] { return kinetic_energy(state) + elastic_energy(state, list, law); };
  const double e0 = total_energy();
  ASSERT_GT(e0, 0.0);
  constexpr int k_steps = 100000, k_every = 1000;
  std::vector<double> energies;
  double worst = 0.0;
  for (int step = 1; step <= k_steps; ++step) {
    velocity_verlet_step(state, list, law, 0.0, 0.05);
    if (step % k_every == 0) {
      energies.push_back(total_energy());
      worst = std::max(worst, std::abs(energies.back() - e0) / e0);
    }
  }
  EXPECT_LT(worst, 5e-3) << "energy error bounded by O(dt^2)";
  const std::size_t tenth = energies.size() / 10;
  double first = 0.0, last = 0.0;
  for (std::size_t k = 0; k < tenth; ++k) {
    first += energies[k] / tenth;
    last += energies[energies.size() - 1 - k] / tenth;
  }
  EXPECT_LT(std::abs(last - first) / e0, 1e-3) << "no secular drift between the first and last tenth";
  EXPECT_GT(list.builds(), 1) << "disks moved enough to rebuild the list";
}

}  // namespace
}  // namespace jamflow
