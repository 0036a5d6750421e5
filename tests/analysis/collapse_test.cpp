// collapse on synthetic data from the paper's model: the f_c and flux collapses and their quality.
#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/analysis/analysis.hpp"
#include "paper_model.hpp"

namespace ja = jamflow::analysis;
using jamflow::analysis::test_model::k_B;
using jamflow::analysis::test_model::k_mu_s;
using jamflow::analysis::test_model::k_phi_c;
using jamflow::analysis::test_model::model_fc;
using jamflow::analysis::test_model::model_Q;

TEST(Collapse, QualityIsZeroForPerfectPowerLawsAndGrowsWithScatter) {
  std::vector<ja::Series> good, bad;
  for (int s = 0; s < 3; ++s) {
    ja::Series g, b;
    for (int i = 0; i < 10; ++i) {
      const double x = std::pow(10.0, 0.1 * i + 0.05 * s);
      g.points.push_back({x, 3.0 * x * x});
      b.points.push_back({x, 3.0 * x * x * (1.0 + 0.2 * s)});
    }
    good.push_back(g);
    bad.push_back(b);
  }
  const auto q_good = ja::collapse_quality(good);
  ASSERT_TRUE(q_good.rms_log_scatter);
  EXPECT_NEAR(*q_good.rms_log_scatter, 0.0, 1e-12);
  EXPECT_GT(q_good.comparisons, 10);
  const auto q_bad = ja::collapse_quality(bad);
  EXPECT_GT(*q_bad.rms_log_scatter, 0.1);
  EXPECT_FALSE(ja::collapse_quality({good[0]}).rms_log_scatter);
}

TEST(Collapse, FcCollapseRecoversSlopeAndMuS) {
  std::vector<ja::FcInput> inputs;
  for (double H : {200.0, 300.0, 400.0}) {
    for (double phi0 : {0.845, 0.85, 0.86, 0.87}) {
      inputs.push_back({phi0, H, model_fc(phi0, H), k_B * (phi0 - k_phi_c)});
    }
  }
  const auto c = ja::fc_collapse(inputs, k_phi_c, k_B);
  ASSERT_EQ(c.rows.size(), 12u);
  EXPECT_DOUBLE_EQ(c.rows.front().H, 200.0);
  // f_c H = 2 mu_s B dphi/(rho_s phi0): the slope is 2 mu_s B/(rho_s phi0) to within phi0's spread.
  const double slope = 2.0 * k_mu_s * k_B / (ja::k_rho_s * 0.855);
  EXPECT_NEAR(*c.slope, slope, 0.02 * slope);
  EXPECT_LT(*c.slope_rms_log, 0.02);
  ASSERT_TRUE(c.quality.rms_log_scatter);
  EXPECT_LT(*c.quality.rms_log_scatter, 1e-9);  // f_c H does not depend on H at all
  EXPECT_NEAR(*c.mu_s_mean, k_mu_s, 1e-12);
  EXPECT_NEAR(*c.mu_s_std, 0.0, 1e-12);
  // F uses phi_c where the data have phi0: mu_s from the slope is off by O(dphi/phi_c).
  EXPECT_NEAR(*c.mu_s_from_slope, k_mu_s, 0.05 * k_mu_s);
}

// A finite-size shift: each H jams at its own phi_c(H). Scaled with one phi_c the f_c curves of
// different H separate; scaled with each H's own they fall on one line again.
TEST(Collapse, PerHPhiCUndoesAFiniteSizeShift) {
  const std::map<double, double> phi_c_of_H = {{25.0, 0.80}, {50.0, 0.82}, {100.0, 0.83}};
  std::vector<ja::FcInput> inputs;
  for (const auto& [H, phi_c] : phi_c_of_H) {
    for (double dphi : {0.01, 0.02, 0.03, 0.04}) {
      const double phi0 = phi_c + dphi;
      // Eq:fc with Pi = B (phi0 - phi_c(H)).
      inputs.push_back({phi0, H, 2.0 * k_mu_s * k_B * dphi / (ja::k_rho_s * phi0 * H), k_B * dphi});
    }
  }
  const auto common = ja::fc_collapse(inputs, 0.81, k_B);
  const auto per_H = ja::fc_collapse(inputs, ja::CriticalFraction(0.81, phi_c_of_H), k_B);
  ASSERT_TRUE(common.quality.rms_log_scatter && per_H.quality.rms_log_scatter);
  EXPECT_GT(*common.quality.rms_log_scatter, 0.3);
  EXPECT_LT(*per_H.quality.rms_log_scatter, 0.05);  // what is left: phi0 in the denominator of Eq:fc
  for (const auto& row : per_H.rows) EXPECT_NEAR(row.dphi, row.phi0 - phi_c_of_H.at(row.H), 1e-15);
  EXPECT_DOUBLE_EQ(ja::CriticalFraction(0.81, phi_c_of_H).at(75.0), 0.81);  // an H without its own

  std::vector<ja::FluxSeriesInput> flux;
  flux.reserve(phi_c_of_H.size());
  for (const auto& [H, phi_c] : phi_c_of_H) flux.push_back({phi_c + 0.005, H, {{1e-3, 10.0, 0.0}}, std::nullopt});
  const auto scaled = ja::flux_collapse(flux, ja::CriticalFraction(0.81, phi_c_of_H));
  ASSERT_EQ(scaled.rows.size(), 3u);  // with 0.81 for all, phi0 = 0.805 (H = 25) would be dropped
  for (const auto& row : scaled.rows) EXPECT_NEAR(row.x, row.f * row.H / 0.005, 1e-9);
}

TEST(Collapse, FluxCollapseRecoversAlphaBeta) {
  std::vector<ja::FluxSeriesInput> inputs;
  for (double H : {300.0, 400.0}) {
    for (double phi0 : {0.85, 0.86}) {
      ja::FluxSeriesInput in{phi0, H, {}, model_fc(phi0, H)};
      for (double ratio = 0.8; ratio <= 2.01; ratio += 0.1) {
        const double f = ratio * *in.f_c;
        in.points.push_back({f, model_Q(phi0, H, f), 0.0});
      }
      inputs.push_back(in);
    }
  }
  const auto c = ja::flux_collapse(inputs, k_phi_c, 1.0);
  EXPECT_FALSE(c.rows.empty());
  ASSERT_TRUE(c.onset.ok) << c.onset.reason;
  // x_c = f_c H/dphi = 2 mu_s B/(rho_s phi0) differs slightly between phi0: beta ~ 1/x_c.
  const double beta = ja::k_rho_s * 0.855 / (2.0 * k_mu_s * k_B);
  EXPECT_NEAR(c.onset.beta, beta, 0.03 * beta);
  EXPECT_NEAR(c.onset.alpha, 0.05, 0.01);
  // Same phi0, different H collapse exactly; different phi0 only to within 1/phi0.
  ASSERT_TRUE(c.quality.rms_log_scatter);
  EXPECT_LT(*c.quality.rms_log_scatter, 0.2);
  EXPECT_GT(c.quality.comparisons, 0);
}

TEST(Collapse, FluxCollapseSkipsUnjammableSeries) {
  const auto c = ja::flux_collapse({{0.84, 300.0, {{1e-5, 100.0, 0.0}}, std::nullopt}}, k_phi_c);
  EXPECT_TRUE(c.rows.empty());
  EXPECT_FALSE(c.onset.ok);
}
