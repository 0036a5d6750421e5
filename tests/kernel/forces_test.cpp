// Forces: the neighbour list against an O(N^2) brute force, Newton's third law, and the
// LAMMPS reference forces of ../shared/reference at round-off, on every step-kernel path this
// CPU runs (kernel_path.hpp); the paths against each other, and thread counts on each path.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <omp.h>

#include "jamflow/integrator.hpp"
#include "jamflow/kernel_path.hpp"
#include "kernel_path_fixture.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

// Every pair and every plate disk, with the minimum image along x: no list, no cells.
void brute_force(const State& state, const LinearSpringDashpot& law, double f, std::vector<double>& fx,
                 std::vector<double>& fz) {
  const std::size_t n = state.size();
  fx.assign(n, 0.0);
  fz.assign(n, 0.0);
  auto add = [&](std::size_t i, double dx, double dz, double d, double dvx, double dvz) {
    const double r = std::sqrt(dx * dx + dz * dz);
    if (r >= d) return std::pair{0.0, 0.0};
    const double nx = dx / r, nz = dz / r;
    const double magnitude = law.normal_force(r - d, dvx * nx + dvz * nz);
    fx[i] += magnitude * nx;
    fz[i] += magnitude * nz;
    return std::pair{magnitude * nx, magnitude * nz};
  };
  for (std::size_t i = 0; i < n; ++i) {
    fx[i] += state.mass[i] * f;
    for (std::size_t j = i + 1; j < n; ++j) {
      double dx = state.x[i] - state.x[j];
      dx -= state.channel.L * std::round(dx / state.channel.L);
      const auto [px, pz] = add(i, dx, state.z[i] - state.z[j], state.radius[i] + state.radius[j],
                                state.vx[i] - state.vx[j], state.vz[i] - state.vz[j]);
      fx[j] -= px;
      fz[j] -= pz;
    }
    for (int plate = 0; plate < static_cast<int>(state.channel.L); ++plate) {
      for (double zp : {-state.channel.half_height(), state.channel.half_height()}) {
        double dx = state.x[i] - plate;
        dx -= state.channel.L * std::round(dx / state.channel.L);
        add(i, dx, state.z[i] - zp, state.radius[i] + 0.5, state.vx[i], state.vz[i]);
      }
    }
  }
}

State random_dense_state(std::uint64_t seed, double L, double H, std::size_t n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  State state = testing::empty_state(n, L, H);
  for (std::size_t i = 0; i < n; ++i) {
    testing::set_disk(state, i, i % 2 ? 1.4 : 1.0, unit(rng) * L, (unit(rng) - 0.5) * (H - 1.0), unit(rng) - 0.5,
                      unit(rng) - 0.5);
  }
  return state;
}

class ForcesOnPath : public jamflow::testing::OnKernelPath {};

TEST_P(ForcesOnPath, NeighbourListEqualsBruteForceWithWrapAndPlates) {
  for (std::uint64_t seed : {1, 2, 3}) {
    for (double L : {4.0, 9.0, 17.0}) {
      State state = random_dense_state(seed, L, 8.0, static_cast<std::size_t>(0.5 * L * 8.0));
      VerletList list(0.3);
      list.rebuild(state);
      const LinearSpringDashpot law{1.0, 0.7};
      // Move every disk by less than half the skin without rebuilding, some across x = 0 / L.
      std::mt19937_64 rng(seed + 100);
      std::uniform_real_distribution<double> shift(-0.1, 0.1);
      for (std::size_t i = 0; i < state.size(); ++i) {
        state.x[i] += shift(rng);
        state.z[i] += shift(rng);
      }
      ASSERT_FALSE(list.needs_rebuild(state));
      const PlateTally tally = compute_forces(state, list, law, 1e-3);
      std::vector<double> fx, fz;
      brute_force(state, law, 1e-3, fx, fz);
      double scale = 0.0;
      for (std::size_t i = 0; i < state.size(); ++i) scale = std::max(scale, std::hypot(fx[i], fz[i]));
      ASSERT_GT(scale, 0.1);  // the configuration really is dense
      for (std::size_t i = 0; i < state.size(); ++i) {
        EXPECT_NEAR(state.fx[i], fx[i], 1e-12 * scale) << "disk " << i << " seed " << seed << " L " << L;
        EXPECT_NEAR(state.fz[i], fz[i], 1e-12 * scale) << "disk " << i << " seed " << seed << " L " << L;
      }
      // Newton's third law: pair forces cancel, so the total force is the body force plus
      // the plates' forces.
      double total_x = 0.0, total_z = 0.0;
      for (std::size_t i = 0; i < state.size(); ++i) {
        total_x += state.fx[i] - state.mass[i] * 1e-3;
        total_z += state.fz[i];
      }
      EXPECT_NEAR(total_x, tally.top_fx + tally.bottom_fx, 1e-12 * scale * state.size());
      EXPECT_NEAR(total_z, tally.top_fz + tally.bottom_fz, 1e-12 * scale * state.size());
    }
  }
}

// Sees every contact and does nothing: makes velocity_verlet_step take its unfused path.
struct ActiveNoOpObserver {
  static constexpr bool k_active = true;
  void pair(std::uint32_t, std::uint32_t, double, double, double, double) {}
  void plate(std::uint32_t, long, bool, double, double, double, double) {}
};

// Without an observer the second half-step is done inside the force pass (compute_forces_and_kick);
// it must give the state of the separate integrate_step_two bit for bit, rebuilds included.
TEST_P(ForcesOnPath, FusedKickIsBitIdenticalToTheSeparateHalfStep) {
  State fused = random_dense_state(5, 17.0, 8.0, static_cast<std::size_t>(0.5 * 17.0 * 8.0));
  std::mt19937_64 rng(11);
  std::normal_distribution<double> velocity(0.0, 0.05);
  for (std::size_t i = 0; i < fused.size(); ++i) {
    fused.vx[i] = velocity(rng) + 0.2;
    fused.vz[i] = velocity(rng);
  }
  State separate = fused;
  VerletList fused_list(0.3), separate_list(0.3);
  const LinearSpringDashpot law{1.0, 0.7};
  for (int step = 0; step < 400; ++step) {
    velocity_verlet_step(fused, fused_list, law, 1e-3, 0.05);
    velocity_verlet_step(separate, separate_list, law, 1e-3, 0.05, ActiveNoOpObserver{});
  }
  ASSERT_GT(fused_list.builds(), 2);  // the list was rebuilt (and the disks re-sorted) on the way
  EXPECT_EQ(fused_list.builds(), separate_list.builds());
  for (std::size_t i = 0; i < fused.size(); ++i) {
    ASSERT_EQ(fused.x[i], separate.x[i]) << "disk " << i;
    ASSERT_EQ(fused.z[i], separate.z[i]) << "disk " << i;
    ASSERT_EQ(fused.vx[i], separate.vx[i]) << "disk " << i;
    ASSERT_EQ(fused.vz[i], separate.vz[i]) << "disk " << i;
    ASSERT_EQ(fused.fx[i], separate.fx[i]) << "disk " << i;
    ASSERT_EQ(fused.fz[i], separate.fz[i]) << "disk " << i;
  }
}

// Records what an observer is shown, pair by pair and plate contact by plate contact.
struct RecordingObserver {
  static constexpr bool k_active = true;
  struct Contact {
    std::uint32_t i;
    long other;  // j, or the plate disk's lattice index
    double dx, dz, force_x, force_z;
  };
  std::vector<Contact> pairs, plates;
  void pair(std::uint32_t i, std::uint32_t j, double dx, double dz, double fx, double fz) {
    pairs.push_back({i, static_cast<long>(j), dx, dz, fx, fz});
  }
  void plate(std::uint32_t i, long n, bool, double dx, double dz, double fx, double fz) {
    plates.push_back({i, n, dx, dz, fx, fz});
  }
};

// The observer reads the pair forces the force pass stored instead of evaluating them again:
// it must see exactly the contacts for_each_contact finds, in the same order, with the same
// separations and the contact law's force (LinearSpringDashpot at v(n+1/2)) at round-off.
TEST_P(ForcesOnPath, ObserverSeesEveryContactWithTheLawsForce) {
  State state = random_dense_state(9, 17.0, 8.0, static_cast<std::size_t>(0.9 * 17.0 * 8.0));
  std::mt19937_64 rng(5);
  std::normal_distribution<double> velocity(0.0, 0.05);
  for (std::size_t i = 0; i < state.size(); ++i) {
    state.vx[i] = velocity(rng) + 0.2;
    state.vz[i] = velocity(rng);
  }
  VerletList list(0.3);
  list.rebuild(state);
  list.rebuild(state);
  const LinearSpringDashpot law{1.0, 0.7};
  RecordingObserver seen;
  compute_forces(state, list, law, 1e-3, seen);
  RecordingObserver expected;
  for_each_contact(
      state, list,
      [&](std::uint32_t i, std::uint32_t j, double dx, double dz, double r, double contact) {
        const double normal_velocity = ((state.vx[i] - state.vx[j]) * dx + (state.vz[i] - state.vz[j]) * dz) / r;
        const double magnitude = law.normal_force(r - contact, normal_velocity);
        expected.pair(i, j, dx, dz, magnitude * dx / r, magnitude * dz / r);
      },
      [&](std::uint32_t i, long n, bool top, double dx, double dz, double r, double contact) {
        const double magnitude = law.normal_force(r - contact, (state.vx[i] * dx + state.vz[i] * dz) / r);
        expected.plate(i, n, top, dx, dz, magnitude * dx / r, magnitude * dz / r);
      });
  ASSERT_GT(expected.pairs.size(), state.size() / 2);  // a dense random placement: many overlaps
  ASSERT_GT(expected.plates.size(), 5u);
  for (const bool plates : {false, true}) {
    const auto& got = plates ? seen.plates : seen.pairs;
    const auto& want = plates ? expected.plates : expected.pairs;
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t c = 0; c < got.size(); ++c) {
      ASSERT_EQ(got[c].i, want[c].i) << "contact " << c;
      ASSERT_EQ(got[c].other, want[c].other) << "contact " << c;
      EXPECT_EQ(got[c].dx, want[c].dx) << "contact " << c;
      EXPECT_EQ(got[c].dz, want[c].dz) << "contact " << c;
      const double scale = std::hypot(want[c].force_x, want[c].force_z);
      ASSERT_GT(scale, 0.0);
      EXPECT_NEAR(got[c].force_x, want[c].force_x, 1e-12 * scale) << "contact " << c;
      EXPECT_NEAR(got[c].force_z, want[c].force_z, 1e-12 * scale) << "contact " << c;
    }
  }
}

// A list asked for 2 threads but built inside a parallel region (nested parallelism off, so
// its own regions get a team of one) must still cover every block: the same pairs and slots
// as a one-thread build.
TEST(Forces, ListBuiltByASmallerTeamIsTheSame) {
  State reference_state = random_dense_state(7, 17.0, 8.0, static_cast<std::size_t>(0.5 * 17.0 * 8.0));
  State nested_state = reference_state;
  VerletList reference(0.3), nested(0.3);
  nested.set_threads(2);
  reference.rebuild(reference_state);
  reference.rebuild(reference_state);
  omp_set_max_active_levels(1);
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    {
      nested.rebuild(nested_state);
      nested.rebuild(nested_state);
    }
  }
  ASSERT_GT(reference.pairs(), 100u);
  EXPECT_EQ(nested.pair_first(), reference.pair_first());
  EXPECT_EQ(nested.pair_second(), reference.pair_second());
  EXPECT_EQ(nested.slot_pair(), reference.slot_pair());
  EXPECT_EQ(nested.chunk_width(), reference.chunk_width());
}

// Records the force each plate disk receives, by lattice index.
struct PlateForceObserver {
  static constexpr bool k_active = true;
  std::map<std::pair<long, bool>, std::pair<double, double>> forces;
  void pair(std::uint32_t, std::uint32_t, double, double, double, double) {}
  void plate(std::uint32_t, long plate, bool top, double, double, double force_x, double force_z) {
    auto& f = forces[{plate, top}];
    f.first -= force_x;
    f.second -= force_z;
  }
};

TEST_P(ForcesOnPath, AgreeWithLammpsReferenceAtRoundOff) {
  const std::string path = std::string(JAMFLOW_REFERENCE_DIR) + "/lammps-forces-50x50.dump";
  std::ifstream in(path);
  if (!in) GTEST_SKIP() << "reference dump not found at " << path;
  std::string line;
  for (int skip = 0; skip < 9; ++skip) std::getline(in, line);  // header through "ITEM: ATOMS ..."
  struct Row {
    int type;
    double radius, mass, x, y, vx, vy, fx, fy;
  };
  std::vector<Row> mobile, plates;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    int id;
    Row row;
    fields >> id >> row.type >> row.radius >> row.mass >> row.x >> row.y >> row.vx >> row.vy >> row.fx >> row.fy;
    (row.type == 3 ? plates : mobile).push_back(row);
  }
  ASSERT_EQ(mobile.size(), 1828u);
  ASSERT_EQ(plates.size(), 100u);
  State state = testing::empty_state(mobile.size(), 50.0, 50.0);
  for (std::size_t i = 0; i < mobile.size(); ++i) {
    const Row& row = mobile[i];
    testing::set_disk(state, i, 2.0 * row.radius, row.x, row.y, row.vx, row.vy);
    ASSERT_DOUBLE_EQ(state.mass[i], row.mass);
  }
  VerletList list(0.3);
  list.rebuild(state);
  PlateForceObserver observer;
  compute_forces(state, list, LinearSpringDashpot{1.0, 1.0}, 1e-4, observer);
  double worst_relative = 0.0, worst_absolute = 0.0;
  for (std::size_t i = 0; i < mobile.size(); ++i) {
    const double difference = std::hypot(state.fx[i] - mobile[i].fx, state.fz[i] - mobile[i].fy);
    worst_absolute = std::max(worst_absolute, difference);
    worst_relative = std::max(worst_relative, difference / std::max(std::hypot(mobile[i].fx, mobile[i].fy), 1e-3));
  }
  for (const Row& row : plates) {
    const auto it = observer.forces.find({std::lround(row.x), row.y > 0});
    const std::pair<double, double> ours = it == observer.forces.end() ? std::pair{0.0, 0.0} : it->second;
    worst_absolute = std::max(worst_absolute, std::hypot(ours.first - row.fx, ours.second - row.fy));
  }
  std::cout << "largest force difference vs LAMMPS: " << worst_absolute << " absolute, " << worst_relative
            << " relative\n";
  EXPECT_LT(worst_absolute, 1e-13);
  EXPECT_LT(worst_relative, 1e-11);
}

// A flowing dense channel, one thread against two, on the path in use: bit-identical states
// (rebuilds and re-sorting on the way included).
TEST_P(ForcesOnPath, ThreadCountDoesNotChangeTheTrajectory) {
  State one = random_dense_state(13, 17.0, 8.0, static_cast<std::size_t>(0.5 * 17.0 * 8.0));
  for (std::size_t i = 0; i < one.size(); ++i) one.vx[i] += 0.2;
  State two = one;
  VerletList one_list(0.3), two_list(0.3);
  two_list.set_threads(2);
  const LinearSpringDashpot law{1.0, 0.7};
  for (int step = 0; step < 60; ++step) {
    velocity_verlet_step(one, one_list, law, 1e-3, 0.05);
    velocity_verlet_step(two, two_list, law, 1e-3, 0.05);
  }
  ASSERT_GT(one_list.builds(), 2);
  EXPECT_EQ(one_list.builds(), two_list.builds());
  for (std::size_t i = 0; i < one.size(); ++i) {
    ASSERT_EQ(one.x[i], two.x[i]) << "disk " << i;
    ASSERT_EQ(one.z[i], two.z[i]) << "disk " << i;
    ASSERT_EQ(one.vx[i], two.vx[i]) << "disk " << i;
    ASSERT_EQ(one.fz[i], two.fz[i]) << "disk " << i;
  }
}

// The path in use against the baseline path (generic; the only path of a native build): the forces of one evaluation
// within round-off (1e-13 of the largest force), and a short flowing run within what round-off grows to.
TEST_P(ForcesOnPath, AgreesWithTheBaselinePathAtRoundOff) {
  const State start = random_dense_state(21, 17.0, 8.0, static_cast<std::size_t>(0.5 * 17.0 * 8.0));
  const LinearSpringDashpot law{1.0, 0.7};
  const auto evolve = [&](KernelPath path, int steps) {
    set_kernel_path(path);
    State state = start;
    VerletList list(0.3);
    list.rebuild(state);
    compute_forces(state, list, law, 1e-3);
    for (int step = 0; step < steps; ++step) velocity_verlet_step(state, list, law, 1e-3, 0.05);
    return state;
  };
  for (const int steps : {0, 50}) {
    const State generic = evolve(supported_kernel_paths().front(), steps);
    const State tested = evolve(GetParam(), steps);
    double scale = 0.0, force_difference = 0.0, position_difference = 0.0;
    for (std::size_t i = 0; i < start.size(); ++i) {
      scale = std::max(scale, std::hypot(generic.fx[i], generic.fz[i]));
      force_difference =
          std::max(force_difference, std::hypot(tested.fx[i] - generic.fx[i], tested.fz[i] - generic.fz[i]));
      position_difference =
          std::max(position_difference, std::hypot(tested.x[i] - generic.x[i], tested.z[i] - generic.z[i]));
    }
    ASSERT_GT(scale, 0.1);
    std::cout << kernel_path_name(GetParam()) << " vs " << kernel_path_name(supported_kernel_paths().front())
              << " after " << steps << " steps: force " << force_difference / scale << " of the largest, position "
              << position_difference << "\n";
    EXPECT_LT(force_difference, (steps == 0 ? 1e-13 : 1e-9) * scale) << steps << " steps";
    EXPECT_LT(position_difference, steps == 0 ? 1e-300 : 1e-10) << steps << " steps";
  }
}

INSTANTIATE_TEST_SUITE_P(EverySupportedPath, ForcesOnPath, jamflow::testing::every_supported_path(),
                         jamflow::testing::path_test_name);

TEST(KernelPath, BestSupportedPathIsUsedAndUnknownPathsAreRefusedByName) {
  const std::vector<KernelPath> supported = supported_kernel_paths();
  ASSERT_FALSE(supported.empty());
  if (std::getenv("JAMFLOW_KERNEL_PATH") == nullptr) {
    EXPECT_EQ(kernel_path(), supported.back());
  }
  try {
    parse_kernel_path("sse9", "JAMFLOW_KERNEL_PATH");
    FAIL() << "an unknown path was accepted";
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("JAMFLOW_KERNEL_PATH"), std::string::npos) << message;
    EXPECT_NE(message.find(kernel_path_name(supported.front())), std::string::npos) << message;
  }
  for (const KernelPath path : compiled_kernel_paths()) {
    const bool runs = std::find(supported.begin(), supported.end(), path) != supported.end();
    if (!runs) {
      EXPECT_THROW(set_kernel_path(path), std::invalid_argument) << kernel_path_name(path);
    }
  }
}

}  // namespace
}  // namespace jamflow
