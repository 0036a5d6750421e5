// The contact law on every step-kernel path: the force each path stores for a pair, and each
// disk's total with its plate contacts, against LinearSpringDashpot evaluated pair by pair in
// scalar code, on random dense configurations (random overlaps and velocities, diameters from
// the bidisperse pair 1 and 1.4, random k and eta).
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/forces.hpp"
#include "jamflow/kernel_path.hpp"
#include "kernel_path_fixture.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

constexpr double k_epsilon = std::numeric_limits<double>::epsilon();

// n disks placed uniformly in an L x H channel (dense enough that most have contacts, some
// overlaps deep), diameters drawn from {1, 1.4}, velocities uniform in [-1, 1]^2.
State random_configuration(std::mt19937_64& rng, double L, double H, std::size_t n) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  State state = testing::empty_state(n, L, H);
  for (std::size_t i = 0; i < n; ++i) {
    const double diameter = unit(rng) < 0.5 ? 1.0 : 1.4;
    testing::set_disk(state, i, diameter, unit(rng) * L, (unit(rng) - 0.5) * (H - 1.0), 2.0 * unit(rng) - 1.0,
                      2.0 * unit(rng) - 1.0);
  }
  return state;
}

// The law along the contact normal, F = -(k u + eta v_n) n (paper, Eq. Force), and the round-off
// it may carry: a few ulps of the terms it is made of. u = r - d loses the ulps of r (the paths
// form r, n and v_n with FMAs and a reciprocal), hence k d rather than k u.
struct ScalarForce {
  double x = 0.0, z = 0.0, tolerance = 0.0;
};
ScalarForce scalar_law(const LinearSpringDashpot& law, double dx, double dz, double dvx, double dvz, double contact) {
  const double r = std::sqrt(dx * dx + dz * dz);
  if (!(r < contact && r > 0.0)) return {};
  const double nx = dx / r, nz = dz / r;
  const double overlap = r - contact;
  const double normal_velocity = dvx * nx + dvz * nz;
  const double magnitude = law.normal_force(overlap, normal_velocity);
  const double scale = law.k * contact + law.eta * (std::abs(dvx) + std::abs(dvz)) + std::abs(magnitude);
  return {magnitude * nx, magnitude * nz, 16.0 * k_epsilon * scale};
}

class ContactLawOnPath : public jamflow::testing::OnKernelPath {};

TEST_P(ContactLawOnPath, EveryPairAndPlateContactIsTheScalarLaw) {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::size_t touching_pairs = 0, plate_contacts = 0;
  double deepest = 0.0;
  for (int configuration = 0; configuration < 12; ++configuration) {
    const double L = std::floor(5.0 + 20.0 * unit(rng));  // the plate lattice is periodic for an integer L
    const double H = 5.0 + 10.0 * unit(rng);
    // 0.7-1.1 disks per unit area: packing fractions about 0.8-1.2, so some overlaps are deep.
    const auto n = static_cast<std::size_t>((0.7 + 0.4 * unit(rng)) * L * H);
    State state = random_configuration(rng, L, H, n);
    const LinearSpringDashpot law{0.5 + 1.5 * unit(rng), 2.0 * unit(rng)};
    VerletList list(0.3);
    list.rebuild(state);
    compute_forces(state, list, law, 0.0);

    // Each pair's stored force on its first disk; exactly 0 where the pair does not touch.
    std::vector<double> expected_x(n, 0.0), expected_z(n, 0.0), tolerance(n, 0.0);
    const double* pair_forces = list.pair_force_records();
    for (std::size_t p = 0; p < list.pairs(); ++p) {
      const std::uint32_t i = list.pair_first()[p];
      const std::uint32_t j = list.pair_second()[p];
      const double dx = state.channel.minimum_image_x(state.x[i] - state.x[j]);
      const double dz = state.z[i] - state.z[j];
      const double contact = state.radius[i] + state.radius[j];
      const ScalarForce f = scalar_law(law, dx, dz, state.vx[i] - state.vx[j], state.vz[i] - state.vz[j], contact);
      if (f.tolerance == 0.0) {
        EXPECT_EQ(pair_forces[2 * p], 0.0) << "pair " << p;
        EXPECT_EQ(pair_forces[2 * p + 1], 0.0) << "pair " << p;
        continue;
      }
      ++touching_pairs;
      deepest = std::max(deepest, (contact - std::hypot(dx, dz)) / contact);
      EXPECT_NEAR(pair_forces[2 * p], f.x, f.tolerance) << "pair " << p << " configuration " << configuration;
      EXPECT_NEAR(pair_forces[2 * p + 1], f.z, f.tolerance) << "pair " << p << " configuration " << configuration;
      expected_x[i] += f.x;
      expected_z[i] += f.z;
      expected_x[j] -= f.x;
      expected_z[j] -= f.z;
      tolerance[i] += 2.0 * f.tolerance;
      tolerance[j] += 2.0 * f.tolerance;
    }
    // Each disk's total: its pairs plus every plate disk (at x = 0 .. L - 1, z = +-H/2) it touches.
    for (std::size_t i = 0; i < n; ++i) {
      for (int plate = 0; plate < static_cast<int>(L); ++plate) {
        for (const double plate_z : {-0.5 * H, 0.5 * H}) {
          const double dx = state.channel.minimum_image_x(state.x[i] - plate);
          const ScalarForce f = scalar_law(law, dx, state.z[i] - plate_z, state.vx[i], state.vz[i],
                                           state.radius[i] + 0.5 * k_plate_diameter);
          if (f.tolerance == 0.0) continue;
          ++plate_contacts;
          expected_x[i] += f.x;
          expected_z[i] += f.z;
          tolerance[i] += 2.0 * f.tolerance;
        }
      }
      EXPECT_NEAR(state.fx[i], expected_x[i], tolerance[i] + 1e-300) << "disk " << i;
      EXPECT_NEAR(state.fz[i], expected_z[i], tolerance[i] + 1e-300) << "disk " << i;
    }
  }
  // The configurations exercise the law: many contacts, deep ones, and plate contacts.
  EXPECT_GT(touching_pairs, 2000u);
  EXPECT_GT(plate_contacts, 100u);
  EXPECT_GT(deepest, 0.2);
}

INSTANTIATE_TEST_SUITE_P(EverySupportedPath, ContactLawOnPath, jamflow::testing::every_supported_path(),
                         jamflow::testing::path_test_name);

}  // namespace
}  // namespace jamflow
