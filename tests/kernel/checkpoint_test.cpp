// Determinism, checkpoint/resume bit-identity, refusal of damaged checkpoints, and shared
// preparation giving the same result as a run from scratch.
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "jamflow/checkpoint.hpp"
#include "jamflow/simulation.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

constexpr const char* k_scene = R"({"phi0": 0.85, "H": 10, "L": 10, "f": 2e-3, "seed": 9, "prep_time": 50,
                                    "stop": {"rule": "fixed", "time": 300}})";

// The result without the wall-clock fields, which are the only ones allowed to differ.
nlohmann::json physics_of(nlohmann::json result) {
  result.erase("wall_seconds");
  result.erase("particle_steps_per_s");
  return result;
}

nlohmann::json run_uninterrupted(const Scene& scene) {
  Simulation simulation(scene);
  EXPECT_TRUE(simulation.run());
  return physics_of(simulation.result());
}

// Runs, pausing after `pause_after` hook calls, checkpoints, restores into a fresh object
// and finishes there.
nlohmann::json run_with_checkpoint(const Scene& scene, int pause_after, Phase* paused_in) {
  Simulation first(scene);
  int calls = 0;
  EXPECT_FALSE(first.run([&](const Progress&) { return ++calls < pause_after; }));
  *paused_in = first.progress().phase;
  const std::vector<unsigned char> bytes = first.checkpoint();
  Simulation resumed = Simulation::restore(scene, bytes);
  EXPECT_TRUE(resumed.run());
  return physics_of(resumed.result());
}

TEST(Checkpoint, SameSceneGivesBitIdenticalResult) {
  const Scene scene = testing::scene_from(k_scene);
  EXPECT_EQ(run_uninterrupted(scene).dump(), run_uninterrupted(scene).dump());
}

TEST(Checkpoint, ResumeIsBitIdenticalInEveryPhase) {
  const Scene scene = testing::scene_from(k_scene);
  const std::string reference = run_uninterrupted(scene).dump();
  std::set<Phase> phases_seen;
  // Hook calls: every 100 FIRE iterations while relaxing, then one per unit of time.
  for (int pause_after : {3, 25, 60, 120, 290}) {
    Phase paused_in = Phase::done;
    EXPECT_EQ(run_with_checkpoint(scene, pause_after, &paused_in).dump(), reference) << "paused after " << pause_after;
    phases_seen.insert(paused_in);
  }
  EXPECT_TRUE(phases_seen.contains(Phase::relax));
  EXPECT_TRUE(phases_seen.contains(Phase::prepare));
  EXPECT_TRUE(phases_seen.contains(Phase::produce));
}

TEST(Checkpoint, ThreadCountDoesNotChangeTheResult) {
  Scene scene = testing::scene_from(k_scene);
  const std::string one = run_uninterrupted(scene).dump();
  scene.threads = 2;
  EXPECT_EQ(run_uninterrupted(scene).dump(), one);
}

TEST(Checkpoint, DamagedOrForeignCheckpointIsRefused) {
  const Scene scene = testing::scene_from(k_scene);
  Simulation simulation(scene);
  int calls = 0;
  simulation.run([&](const Progress&) { return ++calls < 30; });
  const std::vector<unsigned char> good = simulation.checkpoint();
  EXPECT_NO_THROW(Simulation::restore(scene, good));

  std::vector<unsigned char> flipped = good;
  flipped[flipped.size() / 2] ^= 0x10;
  EXPECT_THROW(Simulation::restore(scene, flipped), CheckpointError);
  std::vector<unsigned char> truncated(good.begin(), good.end() - 100);
  EXPECT_THROW(Simulation::restore(scene, truncated), CheckpointError);
  std::vector<unsigned char> not_ours(200, 'x');
  EXPECT_THROW(Simulation::restore(scene, not_ours), CheckpointError);
  EXPECT_THROW(Simulation::restore(scene, {}), CheckpointError);
  Scene other = scene;
  other.seed = 10;
  EXPECT_THROW(Simulation::restore(other, good), CheckpointError);
  other = scene;
  other.f = 1e-3;  // same family, different scene: not a plain restore
  EXPECT_THROW(Simulation::restore(other, good), CheckpointError);
  try {
    Simulation::restore(scene, flipped);
  } catch (const CheckpointError& error) {
    EXPECT_NE(std::string(error.what()).find("checksum"), std::string::npos) << error.what();
  }
}

// The frame's header holds the physics version of the build that wrote it (bytes 12-15, after
// the magic and the format version); another physics version's state is never continued.
TEST(Checkpoint, AnotherPhysicsVersionIsRefusedByName) {
  const Scene scene = testing::scene_from(k_scene);
  Simulation simulation(scene);
  int calls = 0;
  simulation.run([&](const Progress&) { return ++calls < 5; });
  std::vector<unsigned char> other_build = simulation.checkpoint();
  const auto other_version = static_cast<std::uint32_t>(k_physics_version + 1);
  std::memcpy(other_build.data() + 12, &other_version, sizeof other_version);
  try {
    Simulation::restore(scene, other_build);
    ADD_FAILURE() << "a checkpoint of physics version " << other_version << " was resumed";
  } catch (const CheckpointError& error) {
    EXPECT_NE(std::string(error.what()).find("written by physics version " + std::to_string(other_version)),
              std::string::npos)
        << error.what();
  }
  std::vector<unsigned char> format_one = simulation.checkpoint();
  const std::uint32_t one = 1;
  std::memcpy(format_one.data() + 8, &one, sizeof one);
  try {
    Simulation::restore(scene, format_one);
    ADD_FAILURE() << "a format-1 checkpoint was resumed";
  } catch (const CheckpointError& error) {
    EXPECT_NE(std::string(error.what()).find("before physics versions"), std::string::npos) << error.what();
  }
}

TEST(SharedPreparation, PreparedStateGivesTheSameResultAsFromScratch) {
  const Scene first = testing::scene_from(k_scene);
  Simulation preparer(first);
  ASSERT_TRUE(preparer.run_until_prepared());
  EXPECT_TRUE(preparer.prepared());
  const std::vector<unsigned char> prepared = preparer.checkpoint();
  for (double f : {2e-3, 5e-4, 0.0}) {
    Scene scene = first;
    scene.f = f;
    ASSERT_EQ(family_hash(scene), family_hash(first));
    Simulation from_prepared = Simulation::from_prepared(scene, prepared);
    ASSERT_TRUE(from_prepared.run());
    EXPECT_EQ(physics_of(from_prepared.result()).dump(), run_uninterrupted(scene).dump()) << "f = " << f;
  }
  Scene other_family = first;
  other_family.phi0 = 0.86;
  EXPECT_THROW(Simulation::from_prepared(other_family, prepared), CheckpointError);
}

// A job started from a shared preparation reports the rate of its own steps: the prepared
// state's steps (taken by another process, earlier) are in particle_steps but not in the rate.
TEST(SharedPreparation, TheProgressRateCountsOnlyThisProcesssSteps) {
  const Scene scene = testing::scene_from(R"({"phi0": 0.85, "H": 10, "L": 10, "f": 2e-3, "seed": 9, "prep_time": 400,
                                              "stop": {"rule": "fixed", "time": 300}})");
  Simulation preparer(scene);
  ASSERT_TRUE(preparer.run_until_prepared());
  const std::vector<unsigned char> prepared = preparer.checkpoint();
  Simulation job = Simulation::from_prepared(scene, prepared);
  const std::int64_t inherited = job.progress().particle_steps;
  EXPECT_EQ(job.progress().particle_steps_per_s, 0.0);  // nothing of its own yet
  int calls = 0;
  Progress last;
  const auto start = std::chrono::steady_clock::now();
  job.run([&](const Progress& progress) {
    last = progress;
    return ++calls < 10;  // ten units of time: a few percent of the preparation's steps
  });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto own = static_cast<double>(last.particle_steps - inherited);
  ASSERT_GT(own, 0.0);
  ASSERT_GT(static_cast<double>(inherited), 10.0 * own);
  // rate x wall >= own (the run's wall encloses the rate's); a rate counting the inherited
  // steps would be more than ten times too high.
  EXPECT_GE(last.particle_steps_per_s * wall, own * 0.999);
  EXPECT_LT(last.particle_steps_per_s * wall, 5.0 * own);
}

}  // namespace
}  // namespace jamflow
