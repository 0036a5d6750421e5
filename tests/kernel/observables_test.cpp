// Profile binning: the exact area of each disk inside each bin, and the Irving-Kirkwood spread
// of a contact's stress over the bins its segment crosses.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>

#include "jamflow/observables.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

// Every disk's area is shared out over the bins it overlaps, so the bins add up to pi r^2 for
// any centre between the plates (on a bin edge, inside one bin, across two or three), and a bin
// never receives a negative area.
TEST(ProfileBinning, DiskAreasAddUpOverTheBinsTheyCross) {
  const double H = 10.0;
  const ProfileBinning binning(H, 10);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> height(-0.5 * H + 1.3, 0.5 * H - 1.3);  // inside the plates
  const std::size_t n = 400;
  State state = testing::empty_state(n, 10.0, H);
  for (std::size_t i = 0; i < n; ++i) {
    // A few centres exactly on bin edges, the rest anywhere; diameters 1 and 2.6 (three bins).
    const double z = i < 7 ? -3.0 + static_cast<double>(i) : height(rng);
    testing::set_disk(state, i, i % 3 == 0 ? 2.6 : 1.0, 0.5, z, 0.0, 0.0);
  }
  double expected = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    expected += std::acos(-1.0) * state.radius[i] * state.radius[i];
    ProfileSums one;
    one.resize(binning.bins());
    State single = testing::empty_state(1, 10.0, H);
    testing::set_disk(single, 0, 2.0 * state.radius[i], 0.5, state.z[i], 0.0, 0.0);
    binning.add_particles(single, one);
    const double area = std::accumulate(one.area.begin(), one.area.end(), 0.0);
    ASSERT_NEAR(area, std::acos(-1.0) * state.radius[i] * state.radius[i], 1e-13) << "disk at z = " << state.z[i];
    for (const double a : one.area) ASSERT_GE(a, -1e-15) << "disk at z = " << state.z[i];
  }
  ProfileSums all;
  all.resize(binning.bins());
  binning.add_particles(state, all);
  EXPECT_NEAR(std::accumulate(all.area.begin(), all.area.end(), 0.0), expected, 1e-11);
}

// A disk that lies inside one bin gives it its whole area; one centred on an edge gives each of
// the two bins half of it.
TEST(ProfileBinning, OneBinOrHalvesOnAnEdge) {
  const ProfileBinning binning(10.0, 10);
  State state = testing::empty_state(2, 10.0, 10.0);
  testing::set_disk(state, 0, 0.8, 0.5, 0.5, 0.0, 0.0);   // inside bin 5 (0 .. 1)
  testing::set_disk(state, 1, 1.0, 0.5, -2.0, 0.0, 0.0);  // on the edge of bins 2 and 3
  ProfileSums sums;
  sums.resize(binning.bins());
  binning.add_particles(state, sums);
  const double pi = std::acos(-1.0);
  EXPECT_NEAR(sums.area[5], pi * 0.16, 1e-15);
  EXPECT_NEAR(sums.area[2], pi * 0.125, 1e-15);
  EXPECT_NEAR(sums.area[3], pi * 0.125, 1e-15);
}

// A contact's r F is spread along the segment between the centres in proportion to its length
// in each bin, so the bins add up to the whole; a segment inside one bin stays there.
TEST(ProfileBinning, ContactStressIsSpreadInProportionToTheSegment) {
  const ProfileBinning binning(10.0, 10);
  ProfileSums sums;
  sums.resize(binning.bins());
  binning.add_contact(-0.5, 1.5, 2.0, 4.0, sums);  // bins 4 (1/4), 5 (1/2), 6 (1/4)
  EXPECT_NEAR(sums.contact_xz[4], 0.5, 1e-15);
  EXPECT_NEAR(sums.contact_xz[5], 1.0, 1e-15);
  EXPECT_NEAR(sums.contact_xz[6], 0.5, 1e-15);
  EXPECT_NEAR(sums.contact_zz[5], 2.0, 1e-15);
  binning.add_contact(2.25, 2.75, 1.0, 1.0, sums);  // inside bin 7
  EXPECT_EQ(sums.contact_xz[7], 1.0);
  EXPECT_NEAR(std::accumulate(sums.contact_zz.begin(), sums.contact_zz.end(), 0.0), 5.0, 1e-14);
}

}  // namespace
}  // namespace jamflow
