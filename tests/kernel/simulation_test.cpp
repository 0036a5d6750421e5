// The protocol end to end on small scenes: a steady flow obeys the paper's momentum balance,
// a jammed packing at f = 0 has consistent pressures, and a blow-up is reported as unstable.
#include <cmath>
#include <iostream>
#include <numeric>

#include <gtest/gtest.h>

#include "jamflow/checkpoint.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/units.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

std::vector<double> column(const nlohmann::json& result, const char* profile, const char* name) {
  return result.at(profile).at(name).get<std::vector<double>>();
}

nlohmann::json run_to_end(const std::string& scene_text) {
  Simulation simulation(testing::scene_from(scene_text));
  EXPECT_TRUE(simulation.run());
  return simulation.result();
}

class SteadyFlow : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    s_result = run_to_end(R"({"phi0": 0.85, "H": 20, "L": 20, "f": 1e-3, "seed": 3,
                               "stop": {"rule": "fixed", "time": 4000}, "profile_every": 1})");
  }
  static inline nlohmann::json s_result;
};

TEST_F(SteadyFlow, FlowsWithMomentumBalance) {
  const nlohmann::json& r = s_result;
  EXPECT_EQ(r.at("status"), "flowing");
  EXPECT_EQ(r.at("stop_reason"), "fixed_time");
  EXPECT_GT(r.at("Q").get<double>(), r.at("Q_threshold").get<double>());
  EXPECT_LT(r.at("Q_err").get<double>(), 0.05 * r.at("Q").get<double>());
  EXPECT_LT(r.at("force_balance").get<double>(), 1e-2);
  EXPECT_NEAR(r.at("phi0").get<double>(), 0.85, 0.005);
}

// Paper Eq:x, d sigma/dz = -rho_s phi(z) f, integrated from the middle: with the IK
// stress, the shear stress at bin centre z_b is sigma(0) - f rho_s * integral_0^{z_b} phi.
TEST_F(SteadyFlow, ShearStressFollowsLocalMomentumBalance) {
  const auto z = column(s_result, "stress_profile", "z");
  const auto sigma = column(s_result, "stress_profile", "sigma_xz");
  const auto phi = column(s_result, "packing_profile", "phi");
  const double f = 1e-3;
  const std::size_t bins = z.size();
  ASSERT_EQ(bins % 2, 0u);
  const double dz = z[1] - z[0];
  // Cumulative mass density from the lower plate to each bin centre.
  std::vector<double> predicted(bins);
  double integral = 0.0;
  for (std::size_t b = 0; b < bins; ++b) {
    integral += 0.5 * phi[b] * dz;
    predicted[b] = -f * k_rho_s * integral;
    integral += 0.5 * phi[b] * dz;
  }
  // The constant of integration is fixed by the mean (the profile is antisymmetric only
  // within its statistical error).
  const double offset = std::accumulate(sigma.begin(), sigma.end(), 0.0) / bins -
                        std::accumulate(predicted.begin(), predicted.end(), 0.0) / bins;
  const double scale = f * k_rho_s * integral / 2.0;  // |sigma| at the plates
  double worst = 0.0;
  for (std::size_t b = 0; b < bins; ++b) worst = std::max(worst, std::abs(sigma[b] - predicted[b] - offset));
  std::cout << "shear stress: largest deviation from Eq:x " << worst / scale << " of |sigma| at the plates\n";
  EXPECT_LT(worst, 0.05 * scale);
  // Antisymmetry sigma(z) = -sigma(-z) (Eq:tausym), within error.
  for (std::size_t b = 0; b < bins / 2; ++b) EXPECT_NEAR(sigma[b], -sigma[bins - 1 - b], 0.1 * scale) << "bin " << b;
}

// Paper Eq:z: the normal stress is uniform in z, and equals the plate pressure.
TEST_F(SteadyFlow, NormalStressIsUniformAndMatchesPlates) {
  const auto sigma_zz = column(s_result, "stress_profile", "sigma_zz");
  const double plate = s_result.at("plate_pressure").get<double>();
  for (std::size_t b = 0; b < sigma_zz.size(); ++b) EXPECT_NEAR(sigma_zz[b], plate, 0.02 * plate) << "bin " << b;
}

TEST_F(SteadyFlow, ProfilesAreSymmetricAboutTheMidplane) {
  const auto u = column(s_result, "velocity_profile", "u");
  const auto phi = column(s_result, "packing_profile", "phi");
  const double u_max = *std::max_element(u.begin(), u.end());
  ASSERT_GT(u_max, 0.0);
  for (std::size_t b = 0; b < u.size() / 2; ++b) {
    const std::size_t mirror = u.size() - 1 - b;
    EXPECT_NEAR(u[b], u[mirror], 0.05 * u_max) << "bin " << b;
    EXPECT_NEAR(phi[b], phi[mirror], 0.03) << "bin " << b;
  }
  // A plug in the middle, slower layers at the plates (the plug may slip on the plates).
  EXPECT_LT(u.front(), u[u.size() / 2]);
  EXPECT_LT(u.back(), u[u.size() / 2]);
}

// Scene::profile_every thins the profile and virial samples only: the trajectory, Q, the plate
// pressure and the stop are the same bit for bit; the window's profile samples are every
// profile_every-th of its samples; the slowly varying u and phi stay close (the stresses' own
// cost is measured in docs/records/profile-cadence-2026-12-25, not asserted here).
TEST(ProfileCadence, ThinsTheProfileSamplesAndNothingElse) {
  const std::string scene = R"({"phi0": 0.85, "H": 20, "L": 20, "f": 1e-3, "seed": 5, "stop": {"rule": "steady"})";
  const nlohmann::json every = run_to_end(scene + R"(, "profile_every": 1})");
  const nlohmann::json fourth = run_to_end(scene + "}");
  const nlohmann::json sixteenth = run_to_end(scene + R"(, "profile_every": 16})");
  EXPECT_EQ(fourth.at("scene").count("profile_every"), 0u);  // the default stays out of the canonical form
  for (const nlohmann::json* thinned : {&fourth, &sixteenth}) {
    for (const char* key : {"Q", "Q_err", "plate_pressure", "force_balance", "steps", "stop_reason", "status"}) {
      EXPECT_EQ(thinned->at(key), every.at(key)) << key;
    }
    EXPECT_NE(thinned->at("virial_pressure"), every.at("virial_pressure"));
    EXPECT_NEAR(thinned->at("virial_pressure").get<double>(), every.at("virial_pressure").get<double>(),
                0.05 * every.at("virial_pressure").get<double>());
  }
  const auto samples = every.at("window").at("profile_samples").get<std::int64_t>();
  EXPECT_GT(samples, 16);
  EXPECT_EQ(samples, every.at("window").at("samples").get<std::int64_t>());
  EXPECT_EQ(fourth.at("window").at("profile_samples").get<std::int64_t>(), (samples + 3) / 4);
  EXPECT_EQ(sixteenth.at("window").at("profile_samples").get<std::int64_t>(), (samples + 15) / 16);
  const auto u = column(every, "velocity_profile", "u");
  const auto u4 = column(fourth, "velocity_profile", "u");
  const auto phi = column(every, "packing_profile", "phi");
  const auto phi4 = column(fourth, "packing_profile", "phi");
  const double u_max = *std::max_element(u.begin(), u.end());
  for (std::size_t b = 0; b < u.size(); ++b) {
    EXPECT_NEAR(u4[b], u[b], 0.02 * u_max) << "bin " << b;
    EXPECT_NEAR(phi4[b], phi[b], 0.01) << "bin " << b;
  }
}

TEST(JammedPacking, PressuresAgreeAndVanishBelowJamming) {
  // Statically relaxed packings at f = 0 (no preparation flow): the zz part of the virial is
  // the plate pressure exactly; the isotropic virial (Appendix A) differs from it by the
  // stress anisotropy of a finite packing, a few percent with ~1000 disks, so it is compared
  // as a mean over seeds.
  double ratio_sum = 0.0;
  for (int seed : {1, 2, 3}) {
    const nlohmann::json r =
        run_to_end(R"({"phi0": 0.86, "H": 30, "L": 40, "f": 0, "prep_time": 0, "seed": )" + std::to_string(seed) + "}");
    EXPECT_EQ(r.at("status"), "jammed");
    const double plate = r.at("plate_pressure").get<double>();
    const double virial = r.at("virial_pressure").get<double>();
    EXPECT_GT(plate, 1e-3);
    const auto sigma_zz = column(r, "stress_profile", "sigma_zz_contact");
    const double mean_zz = std::accumulate(sigma_zz.begin(), sigma_zz.end(), 0.0) / sigma_zz.size();
    EXPECT_NEAR(mean_zz, plate, 1e-6 * plate);  // exact but for the residual forces of 1e-9
    EXPECT_NEAR(virial, plate, 0.05 * plate);
    ratio_sum += virial / plate;
    EXPECT_NEAR(r.at("relaxed").at("plate_pressure").get<double>(), plate, 1e-6);
  }
  EXPECT_NEAR(ratio_sum / 3.0, 1.0, 0.02);

  const nlohmann::json loose = run_to_end(R"({"phi0": 0.70, "H": 20, "L": 20, "f": 0, "prep_time": 0, "seed": 1})");
  EXPECT_EQ(loose.at("status"), "jammed");
  EXPECT_LT(loose.at("plate_pressure").get<double>(), 1e-5);
  EXPECT_LT(loose.at("relaxed").at("plate_pressure").get<double>(), 1e-5);
}

// stop.rule "static": the relaxation of the placement and nothing else. Its pressure is the
// relaxed packing's (the same numbers as the relaxation of a dynamic f = 0 run of the family),
// at rest, with no MD step taken.
TEST(StaticPacking, RelaxesWithoutDynamicsAndReportsItsPressure) {
  const std::string family = R"("phi0": 0.86, "H": 30, "L": 40, "f": 0, "seed": 2)";
  Simulation simulation(testing::scene_from("{" + family + R"(, "stop": {"rule": "static"}})"));
  EXPECT_TRUE(simulation.run());
  const nlohmann::json r = simulation.result();
  EXPECT_EQ(r.at("status"), "static");
  EXPECT_EQ(r.at("stop_reason"), "relaxed");
  EXPECT_EQ(r.at("steps").get<std::int64_t>(), 0);
  EXPECT_EQ(r.at("production_time").get<double>(), 0.0);
  EXPECT_EQ(r.at("Q").get<double>(), 0.0);
  EXPECT_EQ(kinetic_energy(simulation.state()), 0.0);
  EXPECT_TRUE(r.at("relaxed").at("converged").get<bool>());
  const double Pi = r.at("relaxed").at("plate_pressure").get<double>();
  EXPECT_GT(Pi, 1e-3);
  EXPECT_EQ(r.at("plate_pressure").get<double>(), Pi);
  // Every particle-step is a FIRE iteration: N x iterations.
  EXPECT_EQ(r.at("particle_steps").get<std::int64_t>(),
            r.at("N").get<std::int64_t>() * r.at("relaxed").at("iterations").get<std::int64_t>());
  // The same relaxation as the family's dynamic f = 0 run (which then flows and arrests).
  const nlohmann::json dynamic = run_to_end("{" + family + R"(, "max_time": 50})");
  EXPECT_EQ(dynamic.at("relaxed").at("plate_pressure").get<double>(), Pi);

  const nlohmann::json loose = run_to_end(R"({"phi0": 0.70, "H": 20, "L": 20, "f": 0, "stop": {"rule": "static"}})");
  EXPECT_EQ(loose.at("status"), "static");
  EXPECT_LT(loose.at("plate_pressure").get<double>(), 1e-5);
  EXPECT_EQ(loose.at("steps").get<std::int64_t>(), 0);
}

// stop.prepare: the preparation flow, then FIRE again from rest; it does not start from the
// relaxed placement's pressure and its run took the preparation's MD steps.
TEST(StaticPacking, AfterPreparationRelaxesTheFlowedPacking) {
  const std::string text = R"({"phi0": 0.86, "H": 20, "L": 20, "f": 0, "seed": 1, "prep_time": 100,
                               "stop": {"rule": "static", "prepare": true}})";
  Simulation simulation(testing::scene_from(text));
  EXPECT_TRUE(simulation.run());
  const nlohmann::json r = simulation.result();
  EXPECT_EQ(r.at("status"), "static");
  EXPECT_EQ(r.at("steps").get<std::int64_t>(), 2000);  // prep_time / dt
  EXPECT_EQ(r.at("production_time").get<double>(), 0.0);
  EXPECT_EQ(kinetic_energy(simulation.state()), 0.0);
  EXPECT_GT(r.at("plate_pressure").get<double>(), 1e-3);
  EXPECT_TRUE(r.at("relaxed").at("converged").get<bool>());
  // From the family's prepared state, bit for bit the same result.
  Simulation preparer(testing::scene_from(R"({"phi0": 0.86, "H": 20, "L": 20, "f": 0, "seed": 1, "prep_time": 100})"));
  ASSERT_TRUE(preparer.run_until_prepared());
  Simulation resumed = Simulation::from_prepared(testing::scene_from(text), preparer.checkpoint());
  EXPECT_TRUE(resumed.run());
  EXPECT_EQ(resumed.result().at("plate_pressure").get<double>(), r.at("plate_pressure").get<double>());
  // Without stop.prepare a static scene has no prepared state to start from.
  EXPECT_THROW(Simulation::from_prepared(testing::scene_from(R"({"phi0": 0.86, "H": 20, "L": 20, "f": 0, "seed": 1,
                                                                  "prep_time": 100, "stop": {"rule": "static"}})"),
                                         preparer.checkpoint()),
               CheckpointError);
}

// stop.max_iterations caps the relaxation that ends a static run: reached, the run ends with
// relaxed.converged false after at most the cap in the last growth stage (a tenth in each of the
// four before). With stop.prepare the first relaxation is the family's, capped as every other
// scene's, so the prepared state is shared.
TEST(StaticPacking, TheIterationCapEndsAnUnconvergedRelaxation) {
  const std::string family = R"("phi0": 0.86, "H": 20, "L": 20, "f": 0, "seed": 1)";
  const nlohmann::json full = run_to_end("{" + family + R"(, "stop": {"rule": "static"}})");
  ASSERT_TRUE(full.at("relaxed").at("converged").get<bool>());
  const nlohmann::json capped = run_to_end("{" + family + R"(, "stop": {"rule": "static", "max_iterations": 200}})");
  EXPECT_EQ(capped.at("status"), "static");
  EXPECT_FALSE(capped.at("relaxed").at("converged").get<bool>());
  EXPECT_LE(capped.at("relaxed").at("iterations").get<std::int64_t>(), 4 * 20 + 200);
  EXPECT_GT(capped.at("relaxed").at("max_force").get<double>(), 1e-9);
  const nlohmann::json ample = run_to_end("{" + family + R"(, "stop": {"rule": "static", "max_iterations": 1000000}})");
  EXPECT_EQ(ample.at("relaxed"), full.at("relaxed"));

  const std::string prepared = "{" + family + R"(, "prep_time": 50, "stop": {"rule": "static", "prepare": true)";
  const nlohmann::json prepared_full = run_to_end(prepared + "}}");
  Simulation preparer(testing::scene_from("{" + family + R"(, "prep_time": 50})"));
  ASSERT_TRUE(preparer.run_until_prepared());
  Simulation resumed =
      Simulation::from_prepared(testing::scene_from(prepared + R"(, "max_iterations": 100}})"), preparer.checkpoint());
  EXPECT_TRUE(resumed.run());
  const nlohmann::json prepared_capped = resumed.result();
  EXPECT_FALSE(prepared_capped.at("relaxed").at("converged").get<bool>());
  EXPECT_EQ(prepared_capped.at("steps"), prepared_full.at("steps"));
  EXPECT_LT(prepared_capped.at("relaxed").at("iterations").get<std::int64_t>(),
            prepared_full.at("relaxed").at("iterations").get<std::int64_t>());
}

TEST(JammedPacking, FlowedThenStoppedBelowCriticalForceJams) {
  const nlohmann::json r = run_to_end(R"({"phi0": 0.88, "H": 10, "L": 20, "f": 1e-5, "seed": 2})");
  EXPECT_EQ(r.at("status"), "jammed");
  EXPECT_EQ(r.at("stop_reason"), "jammed");
  EXPECT_LT(std::abs(r.at("Q").get<double>()), r.at("Q_threshold").get<double>());
  EXPECT_GT(r.at("plate_pressure").get<double>(), 1e-3);
}

TEST(Instability, BlowUpIsReportedNotReturnedAsPhysics) {
  Simulation simulation(testing::scene_from(R"({"phi0": 0.9, "H": 6, "L": 6, "f": 10, "dt": 0.2, "prep_time": 0})"));
  EXPECT_TRUE(simulation.run());
  const nlohmann::json r = simulation.result();
  EXPECT_EQ(r.at("status"), "unstable");
  EXPECT_EQ(r.at("stop_reason"), "unstable");
  ASSERT_TRUE(r.contains("unstable"));
  EXPECT_FALSE(r.at("unstable").at("quantity").get<std::string>().empty());
  EXPECT_GT(r.at("unstable").at("step").get<std::int64_t>(), 0);
  EXPECT_FALSE(r.at("reason").get<std::string>().empty());
}

}  // namespace
}  // namespace jamflow

namespace jamflow {
namespace {

// What a run is: jammed only when the jammed rule fired; a settled slow flow is
// below_threshold; a max_time stop while Q still drifts is unsettled, with its drift.
TEST(RunStatus, ASlowSettledFlowIsBelowThresholdNotJammed) {
  // Below jamming the packing accelerates from rest; after 10 time units at f = 1e-6 its Q is
  // far below Q_th = 0.01 but its kinetic energy is far above the jammed bound.
  const nlohmann::json r = run_to_end(R"({"phi0": 0.7, "H": 10, "L": 20, "f": 1e-6, "prep_time": 0,
                                          "stop": {"rule": "fixed", "time": 10}})");
  EXPECT_EQ(r.at("stop_reason"), "fixed_time");
  EXPECT_EQ(r.at("status"), "below_threshold");
  EXPECT_LT(std::abs(r.at("Q").get<double>()), r.at("Q_threshold").get<double>());
}

TEST(RunStatus, AMaxTimeStopWhileDriftingIsUnsettled) {
  // A loose packing from rest keeps speeding up: at max_time = 40 its Q still grows.
  const nlohmann::json r = run_to_end(R"({"phi0": 0.7, "H": 10, "L": 20, "f": 1e-3, "prep_time": 0, "max_time": 40})");
  EXPECT_EQ(r.at("stop_reason"), "max_time");
  EXPECT_EQ(r.at("status"), "unsettled");
  EXPECT_GT(r.at("drift").get<double>(), 0.02);
}

TEST(RunStatus, TheClassifyRuleStopsWhereTheFullRunRecordsItsClassification) {
  // Same scene but for the stop rule: the dynamics are identical, so the classify run stops
  // at exactly the production time the full steady run records as its first classification,
  // on the side of Q_th the steady run's Q lies, and with fewer particle-steps.
  const std::string scene = R"({"phi0": 0.85, "H": 10, "L": 20, "f": 1e-3, "seed": 2, "stop": {"rule": ")";
  const nlohmann::json full = run_to_end(scene + R"(steady"}})");
  const nlohmann::json early = run_to_end(scene + R"(classify"}})");
  ASSERT_EQ(full.at("stop_reason"), "steady");
  ASSERT_TRUE(full.at("classification").is_object());
  const std::string side = full.at("Q").get<double>() > full.at("Q_threshold").get<double>() ? "above" : "below";
  EXPECT_EQ(full.at("classification").at("side"), side);
  EXPECT_EQ(early.at("stop_reason"), "classified");
  EXPECT_EQ(early.at("status"), side == "above" ? "flowing" : "below_threshold");
  EXPECT_EQ(early.at("production_time"), full.at("classification").at("production_time"));
  EXPECT_EQ(early.at("particle_steps"), full.at("classification").at("particle_steps"));
  EXPECT_LT(early.at("particle_steps").get<std::int64_t>(), full.at("particle_steps").get<std::int64_t>());
}

TEST(RunStatus, StopOnBelowEndsOnABelowVerdictAndLeavesAnAboveToTheSteadyRule) {
  // stop_on "below": a settled "above" is recorded and the run goes on, so it ends exactly as
  // the steady-rule run of the same scene (same stop, Q and particle-steps); a settled "below"
  // ends it where the plain classify rule stops.
  const std::string above = R"({"phi0": 0.85, "H": 10, "L": 20, "f": 1e-3, "seed": 2, "stop": {"rule": ")";
  const nlohmann::json full = run_to_end(above + R"(steady"}})");
  const nlohmann::json kept = run_to_end(above + R"(classify", "stop_on": "below"}})");
  ASSERT_EQ(full.at("classification").at("side"), "above");
  EXPECT_EQ(kept.at("classification"), full.at("classification"));
  EXPECT_EQ(kept.at("stop_reason"), "steady");
  EXPECT_EQ(kept.at("Q"), full.at("Q"));
  EXPECT_EQ(kept.at("particle_steps"), full.at("particle_steps"));

  const std::string below = R"({"phi0": 0.85, "H": 10, "L": 20, "f": 4e-4, "seed": 2, "stop": {"rule": "classify")";
  const nlohmann::json plain = run_to_end(below + "}}");
  const nlohmann::json only_below = run_to_end(below + R"(, "stop_on": "below"}})");
  ASSERT_EQ(plain.at("stop_reason"), "classified") << plain.at("status") << " Q " << plain.at("Q");
  ASSERT_EQ(plain.at("classification").at("side"), "below");
  EXPECT_EQ(only_below.at("stop_reason"), "classified");
  EXPECT_EQ(only_below.at("production_time"), plain.at("production_time"));
  EXPECT_EQ(only_below.at("particle_steps"), plain.at("particle_steps"));
}

TEST(RunStatus, APackingOnItsWayToArrestIsNeverClassifiedAbove) {
  // After the preparation flow at prep_force = 5e-3 the switch to f = 1e-6 leaves Q far above
  // Q_th and falling until the packing arrests; the plates then take out far more momentum
  // than M f puts in, so the classifier must not answer "above" on that window.
  const nlohmann::json r = run_to_end(R"({"phi0": 0.85, "H": 10, "L": 20, "f": 1e-6, "seed": 2,
                                          "stop": {"rule": "classify"}})");
  EXPECT_NE(r.at("status"), "flowing") << r.at("stop_reason") << " Q " << r.at("Q");
  EXPECT_NE(r.at("status"), "unstable");
}

}  // namespace
}  // namespace jamflow
