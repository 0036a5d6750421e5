// The neighbour-list rebuild criterion (rows_need_rebuild): rebuild only when the per-row
// displacement bounds no longer prove every pair that can touch listed; motion common to a
// row of cells does not count. Unit cases of the bounds, a brute-force completeness check of
// the list after every step of a flowing channel (with the rebuilds the old per-disk skin/2
// criterion would have needed counted alongside), and rigid translations of a sorted state.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/fire.hpp"
#include "jamflow/integrator.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

constexpr double k_skin = 0.3;

RowDisplacement row(double min_dx, double max_dx, double max_dz_squared = 0.0) {
  RowDisplacement r;
  r.min_dx = min_dx;
  r.max_dx = max_dx;
  r.max_dz_squared = max_dz_squared;
  r.empty = false;
  return r;
}

RowDisplacement empty_row() { return RowDisplacement{}; }

TEST(RebuildCriterion, RigidShiftOfEveryRowNeedsNoRebuild) {
  // Every row moved by 5 (far beyond the skin) as one plug: no pair distance changed.
  const std::vector<RowDisplacement> rows(6, row(5.0, 5.0));
  EXPECT_FALSE(rows_need_rebuild(rows, k_skin));
  // Also a negative plug and a single row (the layout of a list not in cell order).
  EXPECT_FALSE(rows_need_rebuild(std::vector<RowDisplacement>(4, row(-7.5, -7.5)), k_skin));
  EXPECT_FALSE(rows_need_rebuild({row(5.0, 5.0)}, k_skin));
  // No rows, or only empty ones, prove nothing wrong.
  EXPECT_FALSE(rows_need_rebuild({}, k_skin));
  EXPECT_FALSE(rows_need_rebuild({empty_row(), empty_row()}, k_skin));
}

TEST(RebuildCriterion, RowWiderThanSkinNeedsRebuild) {
  // Two disks of one row moved 0.31 apart along x: they may now touch.
  EXPECT_TRUE(rows_need_rebuild({row(0.0, 0.31)}, k_skin));
  EXPECT_TRUE(rows_need_rebuild({row(5.0, 5.0), row(0.0, 0.31), row(5.0, 5.0)}, k_skin));
  // The same range on top of a large common shift counts the same.
  EXPECT_TRUE(rows_need_rebuild({row(4.0, 4.31)}, k_skin));
  // A range just below the skin does not.
  EXPECT_FALSE(rows_need_rebuild({row(0.0, 0.29)}, k_skin));
  EXPECT_FALSE(rows_need_rebuild({row(4.0, 4.29)}, k_skin));
}

TEST(RebuildCriterion, AdjacentRowsWithDifferentShiftsNeedRebuild) {
  // Rigid rows, but adjacent ones slide 0.31 against each other.
  EXPECT_TRUE(rows_need_rebuild({row(0.0, 0.0), row(0.31, 0.31)}, k_skin));
  EXPECT_TRUE(rows_need_rebuild({row(2.0, 2.0), row(2.0, 2.0), row(1.69, 1.69)}, k_skin));
  // The same two rows with an empty row between them: no pair spans two rows of cells.
  EXPECT_FALSE(rows_need_rebuild({row(0.0, 0.0), empty_row(), row(0.31, 0.31)}, k_skin));
  // Just below the limit: shift difference 0.29 with zero ranges.
  EXPECT_FALSE(rows_need_rebuild({row(0.0, 0.0), row(0.29, 0.29)}, k_skin));
  // A shear of rigid rows, 0.29 per row: rows far apart moved far apart, adjacent ones not.
  std::vector<RowDisplacement> shear;
  for (int r = 0; r < 10; ++r) shear.push_back(row(0.29 * r, 0.29 * r));
  EXPECT_FALSE(rows_need_rebuild(shear, k_skin));
  // Deviation and shift add up: half ranges 0.05 + 0.05 plus a shift difference of 0.21.
  EXPECT_TRUE(rows_need_rebuild({row(0.0, 0.1), row(0.21, 0.31)}, k_skin));
  EXPECT_FALSE(rows_need_rebuild({row(0.0, 0.1), row(0.19, 0.29)}, k_skin));
}

TEST(RebuildCriterion, ZDisplacementAndNonFiniteNeedRebuild) {
  // |dz| = 0.16 > skin/2 in one row: that disk alone may close a gap of the skin.
  EXPECT_TRUE(rows_need_rebuild({row(0.0, 0.0), row(0.0, 0.0, 0.16 * 0.16), row(0.0, 0.0)}, k_skin));
  EXPECT_FALSE(rows_need_rebuild({row(0.0, 0.0), row(0.0, 0.0, 0.14 * 0.14), row(0.0, 0.0)}, k_skin));
  // z counts even inside a plug.
  EXPECT_TRUE(rows_need_rebuild({row(5.0, 5.0, 0.16 * 0.16)}, k_skin));
  RowDisplacement bad = row(0.0, 0.0);
  bad.not_finite = true;
  EXPECT_TRUE(rows_need_rebuild({row(0.0, 0.0), bad}, k_skin));
  EXPECT_TRUE(rows_need_rebuild({bad}, k_skin));
  // A NaN that slipped past the flag still triggers (the comparisons are written negated).
  EXPECT_TRUE(rows_need_rebuild({row(0.0, std::numeric_limits<double>::quiet_NaN())}, k_skin));
}

// listed[i * n + j] for every listed pair, both orders. Fails on self pairs and duplicates.
std::vector<unsigned char> listed_matrix(const VerletList& list, std::size_t n) {
  std::vector<unsigned char> listed(n * n, 0);
  EXPECT_EQ(list.pair_first().size(), list.pairs());
  EXPECT_EQ(list.pair_second().size(), list.pairs());
  for (std::size_t p = 0; p < list.pairs(); ++p) {
    const std::uint32_t i = list.pair_first()[p], j = list.pair_second()[p];
    EXPECT_LT(i, n);
    EXPECT_LT(j, n);
    EXPECT_NE(i, j) << "self pair at " << p;
    if (i >= n || j >= n) continue;
    EXPECT_FALSE(listed[i * n + j]) << "pair " << i << "-" << j << " listed twice";
    listed[i * n + j] = listed[j * n + i] = 1;
  }
  return listed;
}

// Every pair whose centres are closer than r_i + r_j (minimum image along x) must be listed,
// and every disk touching a plate disk must be in near_plates(). Returns the failures, in words.
std::vector<std::string> missing_contacts(const State& state, const VerletList& list,
                                          const std::vector<unsigned char>& listed) {
  std::vector<std::string> missing;
  const std::size_t n = state.size();
  const double L = state.channel.L;
  const double inv_L = 1.0 / L;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const double dz = state.z[i] - state.z[j];
      const double contact = state.radius[i] + state.radius[j];
      if (std::abs(dz) >= contact) continue;
      double dx = state.x[i] - state.x[j];
      dx -= L * std::floor(dx * inv_L + 0.5);  // minimum image, whatever the wrapping
      if (dx * dx + dz * dz < contact * contact && !listed[i * n + j]) {
        char text[200];
        std::snprintf(text, sizeof text, "pair %zu-%zu at distance %.12g < r_i + r_j = %.12g not listed", i, j,
                      std::sqrt(dx * dx + dz * dz), contact);
        missing.emplace_back(text);
      }
    }
  }
  std::vector<unsigned char> near(n, 0);
  for (const std::uint32_t i : list.near_plates()) near[i] = 1;
  const double half_height = state.channel.half_height();
  for (std::size_t i = 0; i < n; ++i) {
    const double contact = state.radius[i] + 0.5 * k_plate_diameter;
    const double dz = std::min(std::abs(state.z[i] - half_height), std::abs(state.z[i] + half_height));
    double dx = state.x[i] - std::round(state.x[i]);  // nearest plate disk (integer x)
    if (dx * dx + dz * dz < contact * contact && !near[i]) {
      char text[200];
      std::snprintf(text, sizeof text, "disk %zu touches a plate (distance %.12g < %.12g) but is not near_plates", i,
                    std::sqrt(dx * dx + dz * dz), contact);
      missing.emplace_back(text);
    }
  }
  return missing;
}

std::vector<double> permuted(const std::vector<double>& column, const std::vector<std::uint32_t>& order) {
  std::vector<double> out(column.size());
  for (std::size_t i = 0; i < column.size(); ++i) out[i] = column[order[i]];
  return out;
}

// Largest displacement of a disk from a reference, minimum image along x.
double largest_displacement(const State& state, const std::vector<double>& x0, const std::vector<double>& z0) {
  double worst = 0.0;
  for (std::size_t i = 0; i < state.size(); ++i) {
    const double dx = state.channel.minimum_image_x(state.x[i] - x0[i]);
    const double dz = state.z[i] - z0[i];
    worst = std::max(worst, std::sqrt(dx * dx + dz * dz));
  }
  return worst;
}

// Relaxes the scene's random placement (FIRE, as energy_test does), then runs k_steps
// velocity-Verlet steps at the scene's f, checking the list against the brute force after
// every step and counting the rebuilds of both criteria.
void check_flowing_channel(const Scene& scene) {
  State state = random_placement(scene);
  VerletList list(k_skin);
  list.rebuild(state);
  const LinearSpringDashpot elastic{1.0, 0.0};
  compute_forces(state, list, elastic, 0.0);
  FireState fire;
  fire_relax(state, list, elastic, FireParameters{}, fire, 20000);
  std::fill(state.vx.begin(), state.vx.end(), 0.0);
  std::fill(state.vz.begin(), state.vz.end(), 0.0);

  const LinearSpringDashpot law{1.0, scene.eta};
  list.rebuild(state);
  compute_forces(state, list, law, scene.f);
  const std::size_t n = state.size();
  ASSERT_GT(n, 200u);
  ASSERT_GT(list.row_start().size(), 3u) << "sorted: the criterion works on several rows";

  std::vector<unsigned char> listed = listed_matrix(list, n);
  // The old criterion, simulated on the same trajectory: its own reference positions, reset
  // whenever some disk has moved more than skin/2 from them.
  std::vector<double> old_x = state.x, old_z = state.z;
  // The positions at the list's last build, for counting the steps the list was kept although
  // some disk had moved more than skin/2 since its build.
  std::vector<double> build_x = state.x, build_z = state.z;
  std::int64_t builds = list.builds();
  const std::int64_t builds_at_start = builds;
  std::int64_t old_rebuilds = 0, kept_beyond_old_limit = 0;
  double travel = 0.0;  // centre-of-mass displacement along x
  double total_mass = 0.0;
  for (std::size_t i = 0; i < n; ++i) total_mass += state.mass[i];

  constexpr int k_steps = 3000;
  for (int step = 1; step <= k_steps; ++step) {
    velocity_verlet_step(state, list, law, scene.f, scene.dt);
    double momentum = 0.0;
    for (std::size_t i = 0; i < n; ++i) momentum += state.mass[i] * state.vx[i];
    travel += scene.dt * momentum / total_mass;
    const bool rebuilt = list.builds() != builds;
    if (rebuilt) {
      ASSERT_EQ(list.builds(), builds + 1) << "at most one rebuild per step";
      builds = list.builds();
      if (!list.order().empty()) {
        ASSERT_EQ(list.order().size(), n);
        old_x = permuted(old_x, list.order());
        old_z = permuted(old_z, list.order());
      }
      build_x = state.x;
      build_z = state.z;
      listed = listed_matrix(list, n);
    } else if (largest_displacement(state, build_x, build_z) > 0.5 * k_skin) {
      ++kept_beyond_old_limit;
    }
    if (largest_displacement(state, old_x, old_z) > 0.5 * k_skin) {
      ++old_rebuilds;
      old_x = state.x;
      old_z = state.z;
    }
    // After a step the list is valid for the current positions (the fused check in the
    // integrator and the standalone one agree on it).
    ASSERT_FALSE(list.needs_rebuild(state)) << "step " << step;
    const std::vector<std::string> missing = missing_contacts(state, list, listed);
    ASSERT_TRUE(missing.empty()) << "step " << step << " (builds " << list.builds() << "): " << missing.size()
                                 << " missing, first: " << missing.front();
  }
  const std::int64_t new_rebuilds = list.builds() - builds_at_start;
  std::printf("flowing channel (N = %zu, f = %g, %d steps, centre of mass moved %.3g): %lld rebuilds with the row "
              "criterion, %lld with the per-disk skin/2 criterion; %lld steps kept the list past the per-disk "
              "limit\n",
              n, scene.f, k_steps, travel, static_cast<long long>(new_rebuilds), static_cast<long long>(old_rebuilds),
              static_cast<long long>(kept_beyond_old_limit));
  const std::string tag = "_f" + std::to_string(scene.f);
  ::testing::Test::RecordProperty("rebuilds_row_criterion" + tag, std::to_string(new_rebuilds));
  ::testing::Test::RecordProperty("rebuilds_per_disk_criterion" + tag, std::to_string(old_rebuilds));
  EXPECT_GT(travel, 10.0 * k_skin) << "the channel flows";
  EXPECT_GT(new_rebuilds, 0) << "the flow is not a pure plug: the list had to be rebuilt";
  EXPECT_LT(new_rebuilds, old_rebuilds) << "the row criterion rebuilds less often than the per-disk one";
  EXPECT_GT(kept_beyond_old_limit, 0);
}

TEST(RebuildCriterion, ListStaysCompleteAlongAFlowingChannelWithFewerRebuilds) {
  for (const char* f : {"1e-3", "1e-2"}) {
    SCOPED_TRACE(std::string("f = ") + f);
    check_flowing_channel(
        testing::scene_from(std::string(R"({"phi0": 0.85, "H": 20, "L": 20, "seed": 3, "f": )") + f + "}"));
    if (HasFatalFailure()) return;
  }
}

TEST(RebuildCriterion, RigidTranslationNeedsNoRebuildButOneMovedDiskDoes) {
  const Scene scene = testing::scene_from(R"({"phi0": 0.85, "H": 20, "L": 20, "f": 0, "seed": 4})");
  State state = random_placement(scene);
  VerletList list(k_skin);
  list.rebuild(state);  // the first build keeps the order
  list.rebuild(state);  // the second sorts by cell: several rows
  const std::size_t n = state.size();
  const auto& row_start = list.row_start();
  ASSERT_GT(row_start.size(), 3u);
  ASSERT_EQ(row_start.back(), n);
  ASSERT_FALSE(list.needs_rebuild(state));
  const State listed_state = state;

  // Every disk moved by 3.7 along x (more than 12 skins): nothing changed for the list.
  for (std::size_t i = 0; i < n; ++i) state.x[i] += 3.7;
  EXPECT_FALSE(list.needs_rebuild(state));
  EXPECT_TRUE(missing_contacts(state, list, listed_matrix(list, n)).empty());

  // One disk moved a further 0.31: it may touch a disk it was not listed with.
  const std::size_t moved = n / 2;
  state.x[moved] += 0.31;
  EXPECT_TRUE(list.needs_rebuild(state));
  state.x[moved] -= 0.31 - 0.29;  // 0.29 beyond the plug: still proven complete
  EXPECT_FALSE(list.needs_rebuild(state));
  state.x[moved] = listed_state.x[moved] + 3.7;
  state.z[moved] += 0.16;  // |dz| > skin/2
  EXPECT_TRUE(list.needs_rebuild(state));

  // A shear of rigid rows, 0.25 more per row (adjacent rows slide less than the skin): no
  // rebuild, and the brute force confirms that every touching pair is listed.
  state = listed_state;
  for (std::size_t r = 0; r + 1 < row_start.size(); ++r) {
    for (std::uint32_t i = row_start[r]; i < row_start[r + 1]; ++i) state.x[i] += 0.25 * static_cast<double>(r);
  }
  EXPECT_FALSE(list.needs_rebuild(state));
  const std::vector<std::string> missing = missing_contacts(state, list, listed_matrix(list, n));
  EXPECT_TRUE(missing.empty()) << missing.size() << " missing, first: " << (missing.empty() ? "" : missing.front());
  // The same shear at 0.31 per row is not proven.
  state = listed_state;
  for (std::size_t r = 0; r + 1 < row_start.size(); ++r) {
    for (std::uint32_t i = row_start[r]; i < row_start[r + 1]; ++i) state.x[i] += 0.31 * static_cast<double>(r);
  }
  EXPECT_TRUE(list.needs_rebuild(state));
}

}  // namespace
}  // namespace jamflow
