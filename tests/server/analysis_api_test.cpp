// jamflow-server integration tests of one sweep's analysis: flux, fc, pressure and collapse on
// the synthetic material and on real runs' sides.
#include "server_fixture.hpp"

using namespace jamflow::test;  // NOLINT(google-build-using-namespace): the fixture's names

TEST_F(ServerFixture, AnalysisEndpointsReproduceTheSyntheticMaterial) {
  start();
  json request = {{"name", "paper"}, {"phi0", {0.835, 0.84, 0.845, 0.85, 0.86, 0.87}}, {"H", {100, 200}}, {"f", {0}}};
  // Forces around f_c of every (phi0, H): the union of relative grids.
  std::vector<double> forces{0.0};
  for (double phi0 : {0.845, 0.85, 0.86, 0.87}) {
    for (double H : {100.0, 200.0}) {
      for (double r = 0.7; r < 2.05; r += 0.1) forces.push_back(r * model_fc(phi0, H));
    }
  }
  request["f"] = forces;
  const auto id = post_sweep(request);
  ASSERT_GT(id, 0);
  work_all();

  const auto flux = get_json("/v1/sweeps/" + std::to_string(id) + "/flux");
  ASSERT_EQ(flux.at("series").size(), 12u);
  for (const auto& s : flux.at("series")) {
    double last = -1.0;
    for (const auto& p : s.at("points")) {
      EXPECT_GT(p.at("f").get<double>(), last);  // sorted by f, f = 0 left out
      last = p.at("f");
    }
  }

  const auto fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc");
  EXPECT_TRUE(fc.at("search").is_null());
  int bracketed = 0;
  for (const auto& s : fc.at("series")) {
    const double phi0 = s.at("phi0"), H = s.at("H");
    if (phi0 <= k_phi_c) {
      EXPECT_EQ(s.at("state"), "all_above") << phi0;  // flows at every force: no f_c
      continue;
    }
    ASSERT_EQ(s.at("state"), "bracketed") << s.dump();
    ++bracketed;
    EXPECT_EQ(s.at("Q_threshold"), 1e-4 * H * H);
    // Q crosses Q_th between f_low and f_high.
    EXPECT_LE(model_Q(phi0, H, s.at("f_low")), 1e-4 * H * H);
    EXPECT_GT(model_Q(phi0, H, s.at("f_high")), 1e-4 * H * H);
    EXPECT_EQ(s.at("f_c"), s.at("f_high"));
  }
  EXPECT_EQ(bracketed, 8);

  const auto pressure = get_json("/v1/sweeps/" + std::to_string(id) + "/pressure");
  ASSERT_EQ(pressure.at("series").size(), 2u);
  const auto& fit = pressure.at("combined").at("fit");
  ASSERT_TRUE(fit.at("ok").get<bool>()) << fit.dump();
  EXPECT_NEAR(fit.at("B").get<double>(), k_B, 1e-3);
  EXPECT_NEAR(fit.at("phi_c").get<double>(), k_phi_c, 1e-3);
  EXPECT_EQ(fit.at("points_used"), 8);  // phi0 = 0.835 and 0.84 have P below 1e-5
  EXPECT_NEAR(fit.at("range").at("min").get<double>(), 0.845, 1e-12);
  EXPECT_EQ(pressure.at("combined").at("threshold").at("state"), "bracketed");
  EXPECT_NEAR(pressure.at("combined").at("threshold").at("phi_c").get<double>(), 0.845, 1e-12);
  const auto narrowed = get_json("/v1/sweeps/" + std::to_string(id) + "/pressure?fit_max=0.855");
  EXPECT_EQ(narrowed.at("combined").at("fit").at("points_used"), 4);
  get_json("/v1/sweeps/" + std::to_string(id) + "/pressure?fit_max=abc", 400);

  const auto collapse = get_json("/v1/sweeps/" + std::to_string(id) + "/collapse");
  EXPECT_EQ(collapse.at("phi_c_source"), "pressure_fit");
  EXPECT_NEAR(collapse.at("phi_c").get<double>(), k_phi_c, 1e-3);
  const auto& fct = collapse.at("fc_scaling");
  EXPECT_EQ(fct.at("equation"), "Eq:scaling_fc");
  ASSERT_EQ(fct.at("rows").size(), 8u);
  for (const auto& row : fct.at("rows")) {
    // The rule finds where Q crosses Q_th, at eps_th above the onset, to within one grid step.
    const double phi0 = row.at("phi0"), H = row.at("H");
    const double eps_th = std::sqrt(1e-4 / (k_alpha * std::sqrt(phi0 - k_phi_c)));
    const double fc = model_fc(phi0, H);
    EXPECT_GE(row.at("fc_H").get<double>(), H * fc * (1.0 + eps_th) * (1 - 1e-9));
    EXPECT_LE(row.at("fc_H").get<double>(), H * fc * (1.0 + eps_th + 0.1) * (1 + 1e-9));
    // A one-seed grid is one sample: its f_c is the bracket's, with no interval.
    EXPECT_EQ(row.at("f_c_rule"), "bracket");
    EXPECT_DOUBLE_EQ(row.at("f_c").get<double>() * H, row.at("fc_H").get<double>());
    EXPECT_TRUE(row.at("f_c_ci_low").is_null());
  }
  // f_c H does not depend on H in the model: the f_c collapse is good to the force grid's 10 %.
  ASSERT_FALSE(fct.at("quality").at("rms_log_scatter").is_null());
  EXPECT_LT(fct.at("quality").at("rms_log_scatter").get<double>(), 0.1);
  EXPECT_GT(fct.at("F_slope").get<double>(), 0.0);
  // mu_s from the rows: f_c by the threshold rule lies above the onset, so a little above mu_s.
  EXPECT_NEAR(fct.at("mu_s").at("mean").get<double>(), k_mu_s * 1.15, 0.05);
  const auto& flt = collapse.at("flux_scaling");
  EXPECT_EQ(flt.at("equation"), "Eq:scaling");
  EXPECT_FALSE(flt.at("rows").empty());
  ASSERT_FALSE(flt.at("quality").at("rms_log_scatter").is_null());
  EXPECT_LT(flt.at("quality").at("rms_log_scatter").get<double>(), 0.3);
  ASSERT_TRUE(flt.at("onset_fit").at("ok").get<bool>()) << flt.at("onset_fit").dump();
  EXPECT_GT(flt.at("onset_fit").at("alpha").get<double>(), 0.0);
  EXPECT_GT(flt.at("onset_fit").at("beta").get<double>(), 0.0);

  const auto given = get_json("/v1/sweeps/" + std::to_string(id) + "/collapse?phi_c=0.843&eps_max=0.5");
  EXPECT_EQ(given.at("phi_c_source"), "query");
  EXPECT_EQ(given.at("phi_c"), 0.843);
  EXPECT_EQ(given.at("flux_scaling").at("onset_fit").at("eps_max"), 0.5);
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(id) + "/collapse?phi_c=2", 400).at("field"), "phi_c");
}

// A pressure sweep (f = 0 only) and a force sweep submitted apart: the force sweep's collapse
// takes phi_c from the other sweep's fits, combined or per H.
TEST_F(ServerFixture, CollapseTakesPhiCFromAnotherSweepCombinedOrPerH) {
  start();
  const auto pressure_id =
      post_sweep({{"phi0", {0.835, 0.84, 0.845, 0.85, 0.86, 0.87}}, {"H", {100, 200}}, {"f", {0}}});
  std::vector<double> forces;
  for (double phi0 : {0.85, 0.86}) {
    for (double H : {100.0, 200.0}) {
      for (double r = 0.7; r < 2.05; r += 0.1) forces.push_back(r * model_fc(phi0, H));
    }
  }
  const auto force_id = post_sweep({{"phi0", {0.85, 0.86}}, {"H", {100, 200}}, {"f", forces}});
  work_all();
  const std::string path = "/v1/sweeps/" + std::to_string(force_id) + "/collapse";
  EXPECT_EQ(get_json(path, 409).at("field"), "phi_c");  // no f = 0 points of its own

  const auto combined = get_json(path + "?pressure_sweep=" + std::to_string(pressure_id) + "&phi_c_per_H=false");
  EXPECT_EQ(combined.at("phi_c_source"), "pressure_fit");
  EXPECT_EQ(combined.at("pressure_sweep"), pressure_id);
  EXPECT_NEAR(combined.at("phi_c").get<double>(), k_phi_c, 1e-3);
  EXPECT_NEAR(combined.at("B").get<double>(), k_B, 1e-3);
  EXPECT_TRUE(combined.at("phi_c_per_H").is_null());
  EXPECT_EQ(combined.at("fc_scaling").at("rows").size(), 4u);

  // Per H is the default: each channel with its own phi_c(H).
  const auto per_H = get_json(path + "?pressure_sweep=" + std::to_string(pressure_id));
  ASSERT_EQ(per_H.at("phi_c_per_H").size(), 2u);
  EXPECT_EQ(per_H, get_json(path + "?pressure_sweep=" + std::to_string(pressure_id) + "&phi_c_per_H=true"));
  EXPECT_TRUE(get_json(path + "?pressure_sweep=" + std::to_string(pressure_id) + "&phi_c=0.84")
                  .at("phi_c_per_H")
                  .is_null());  // a phi_c given scales every H
  for (const auto& entry : per_H.at("phi_c_per_H")) EXPECT_NEAR(entry.at("phi_c").get<double>(), k_phi_c, 1e-3);
  for (const auto& row : per_H.at("fc_scaling").at("rows")) {
    const double H = row.at("H");
    const auto& fits = per_H.at("phi_c_per_H");
    const double phi_c = fits[0].at("H") == H ? fits[0].at("phi_c").get<double>() : fits[1].at("phi_c").get<double>();
    EXPECT_NEAR(row.at("phi0_minus_phi_c").get<double>(), row.at("phi0").get<double>() - phi_c, 1e-12);
  }

  // The force sweep split in two: ?with= joins the halves into the same tables.
  const auto low_id = post_sweep({{"phi0", {0.85, 0.86}}, {"H", {100}}, {"f", forces}});
  const auto high_id = post_sweep({{"phi0", {0.85, 0.86}}, {"H", {200}}, {"f", forces}});
  work_all();
  const auto joined =
      get_json("/v1/sweeps/" + std::to_string(low_id) + "/collapse?pressure_sweep=" + std::to_string(pressure_id) +
               "&with=" + std::to_string(high_id) + "," + std::to_string(force_id));
  EXPECT_EQ(joined.at("with").size(), 2u);
  EXPECT_EQ(joined.at("fc_scaling").at("rows").size(), 4u);  // shared jobs counted once
  EXPECT_EQ(joined.at("flux_scaling").at("rows").size(), combined.at("flux_scaling").at("rows").size());
  EXPECT_EQ(get_json(path + "?with=" + std::to_string(low_id) + ",999", 404).at("field"), "with");

  EXPECT_EQ(get_json(path + "?pressure_sweep=999", 404).at("field"), "pressure_sweep");
  EXPECT_EQ(get_json(path + "?pressure_sweep=abc", 404).at("field"), "pressure_sweep");
  EXPECT_EQ(get_json(path + "?pressure_sweep=" + std::to_string(pressure_id) + "&phi_c_per_H=maybe", 400).at("field"),
            "phi_c_per_H");
}

// /pressure reads the static pressure Pi per (phi0, H, seed) by default: a pressure_jobs static
// sweep's jobs are stop.rule static relaxations; a dynamic f = 0 run still moving at its end is
// named in `moving` and its plate pressure enters no fit (source arrested leaves the point out);
// phi_c(H) = phi_c_inf - c/H over the per-H fits gives phi_c_inf with its interval.
TEST_F(ServerFixture, PressureIsTheStaticPressureAndNamesMovingRuns) {
  start();
  auto phi_c_of = [](double H) { return k_phi_c - 0.83 / H; };
  auto Pi_of = [&](double phi0, double H, std::uint64_t seed) {
    return std::max(0.0, k_B * (phi0 - phi_c_of(H)) + 2e-4 * (static_cast<double>(seed) - 2.0) * (phi0 - 0.82));
  };
  const std::vector<double> phi0s{0.80, 0.81, 0.82, 0.83, 0.84, 0.85, 0.86, 0.87};
  const auto static_id = post_sweep({{"phi0", phi0s},
                                     {"H", {25, 50, 100}},
                                     {"f", {0}},
                                     {"seeds", {1, 2, 3}},
                                     {"pressure_jobs", "static"},
                                     {"defaults", {{"L", 100}}}});
  for (const auto& job : store().sweep_jobs(static_id)) {
    EXPECT_EQ(json::parse(job.scene_json).at("stop"), json({{"rule", "static"}})) << job.scene_json;
  }
  const auto dynamic_id = post_sweep({{"phi0", phi0s}, {"H", {100}}, {"f", {0}}, {"defaults", {{"L", 100}}}});
  work_all_with([&](const json& scene, json& result) {
    const double phi0 = scene.at("phi0"), H = scene.at("H");
    const double Pi = Pi_of(phi0, H, scene.at("seed").get<std::uint64_t>());
    result["relaxed"]["plate_pressure"] = Pi;
    if (scene.at("stop").at("rule") == "static") {
      result.update({{"status", "static"},
                     {"stop_reason", "relaxed"},
                     {"Q", 0.0},
                     {"plate_pressure", Pi},
                     {"plate_pressure_err", 0.0},
                     {"steps", 0}});
    } else if (phi0 <= 0.85) {  // a plug still sliding at max_time: a kinetic pressure
      result.update({{"status", "flowing"},
                     {"stop_reason", "max_time"},
                     {"Q", 20.0 * ja::flux_threshold(H)},
                     {"plate_pressure", 5.0 * Pi + 0.01},
                     {"production_time", 5000.0}});
    } else {
      result.update(
          {{"status", "jammed"}, {"stop_reason", "jammed"}, {"plate_pressure", Pi + 1e-6}, {"production_time", 800.0}});
    }
  });

  const json answer = get_json("/v1/sweeps/" + std::to_string(static_id) + "/pressure");
  EXPECT_EQ(answer.at("source"), "static");
  EXPECT_EQ(answer.at("rule_fit"), ja::k_pressure_fit_rule);
  EXPECT_NE(answer.at("rule_fit").get<std::string>().find("slope at phi_c"), std::string::npos);
  ASSERT_EQ(answer.at("series").size(), 3u);
  for (const auto& series : answer.at("series")) {
    const double H = series.at("H");
    EXPECT_EQ(series.at("points").size(), 24u);
    const auto& fit = series.at("fit");
    ASSERT_TRUE(fit.at("ok").get<bool>()) << fit.dump();
    EXPECT_GT(fit.at("phi_c_err").get<double>(), 0.0);
    EXPECT_NEAR(fit.at("phi_c").get<double>(), phi_c_of(H), 4 * fit.at("phi_c_err").get<double>() + 2e-4);
    // The slope-at-phi_c fit (analysis::k_pressure_fit_rule): the seeds' mean Pi is the line
    // B (phi0 - phi_c(H)), so both 95 % intervals hold the truth and C is small.
    EXPECT_EQ(fit.at("model"), "quadratic");
    EXPECT_LE(fit.at("phi_c_interval95").at("low").get<double>(), phi_c_of(H)) << fit.dump();
    EXPECT_GE(fit.at("phi_c_interval95").at("high").get<double>(), phi_c_of(H)) << fit.dump();
    EXPECT_TRUE(fit.at("phi_c_interval95").at("bounded").get<bool>());
    EXPECT_LE(fit.at("B_interval95").at("low").get<double>(), k_B) << fit.dump();
    EXPECT_GE(fit.at("B_interval95").at("high").get<double>(), k_B) << fit.dump();
    EXPECT_LT(std::abs(fit.at("C").get<double>()), 4 * fit.at("C_err").get<double>() + 1e-6);
    EXPECT_GT(fit.at("range").at("min").get<double>(), phi_c_of(H));
    EXPECT_EQ(series.at("threshold").at("state"), "bracketed");
    EXPECT_TRUE(answer.at("moving").empty());
  }
  const auto& finite = answer.at("finite_size");
  ASSERT_TRUE(finite.at("ok").get<bool>()) << finite.dump();
  EXPECT_EQ(finite.at("channels").size(), 3u);
  EXPECT_NEAR(finite.at("phi_c_inf").get<double>(), k_phi_c, 4 * finite.at("phi_c_inf_err").get<double>() + 5e-4);
  EXPECT_LT(finite.at("interval95").at("low").get<double>(), finite.at("phi_c_inf").get<double>());
  EXPECT_GT(finite.at("interval95").at("high").get<double>(), finite.at("phi_c_inf").get<double>());
  EXPECT_NEAR(finite.at("c").get<double>(), 0.83, 0.1);

  // The dynamic sweep: P is still the static Pi; the moving runs are named, their P nowhere.
  const std::string path = "/v1/sweeps/" + std::to_string(dynamic_id) + "/pressure";
  const json by_default = get_json(path);
  EXPECT_EQ(by_default.at("source"), "static");
  ASSERT_EQ(by_default.at("series").size(), 1u);
  const auto& points = by_default.at("series").at(0).at("points");
  ASSERT_EQ(points.size(), 8u);
  for (const auto& p : points) {
    const double phi0 = p.at("phi0");
    EXPECT_EQ(p.at("P").get<double>(), Pi_of(phi0, 100, 1));
    EXPECT_EQ(p.at("P_arrested").is_null(), phi0 <= 0.85) << p.dump();
  }
  ASSERT_EQ(by_default.at("moving").size(), 6u);
  for (const auto& m : by_default.at("moving")) {
    EXPECT_LE(m.at("phi0").get<double>(), 0.85);
    EXPECT_EQ(m.at("status"), "flowing");
    EXPECT_NE(m.at("reason").get<std::string>().find("still moving"), std::string::npos);
  }
  const json arrested = get_json(path + "?source=arrested");
  EXPECT_EQ(arrested.at("source"), "arrested");
  ASSERT_EQ(arrested.at("series").at(0).at("points").size(), 2u);  // phi0 = 0.86 and 0.87 arrested
  EXPECT_EQ(arrested.at("moving").size(), 6u);
  for (const auto& p : arrested.at("series").at(0).at("points")) {
    EXPECT_EQ(p.at("P").get<double>(), Pi_of(p.at("phi0").get<double>(), 100, 1) + 1e-6);
  }
  const json refused = get_json(path + "?source=dynamic", 400);
  EXPECT_EQ(refused.at("field"), "source");
  EXPECT_NE(refused.at("error").get<std::string>().find("static, arrested"), std::string::npos) << refused.dump();
  EXPECT_EQ(get_json(path + "?source=static&source=arrested", 400).at("field"), "source");

  // The collapse takes phi_c from the same static pressure.
  const json collapse = get_json("/v1/sweeps/" + std::to_string(static_id) + "/collapse?phi_c_per_H=true");
  EXPECT_EQ(collapse.at("pressure_source"), "static");
  EXPECT_NEAR(collapse.at("phi_c").get<double>(), answer.at("combined").at("fit").at("phi_c").get<double>(), 1e-15);
  for (const auto& entry : collapse.at("phi_c_per_H")) {
    for (const auto& series : answer.at("series")) {
      if (series.at("H") == entry.at("H")) EXPECT_EQ(entry.at("phi_c"), series.at("fit").at("phi_c"));
    }
  }
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(static_id) + "/collapse?source=x", 400).at("field"), "source");

  // pressure_jobs takes static or dynamic, and is not for an fc_search.
  post_sweep({{"phi0", {0.85}}, {"H", {25}}, {"f", {0}}, {"pressure_jobs", "yes"}}, 400);
  post_sweep({{"phi0", {0.85}}, {"H", {25}}, {"fc_search", json::object()}, {"pressure_jobs", "static"}}, 400);
}

TEST_F(ServerFixture, CollapseWithoutPhiCIs409) {
  start();
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5, 2e-5}}});
  work_all();
  const auto doc = get_json("/v1/sweeps/" + std::to_string(id) + "/collapse", 409);
  EXPECT_EQ(doc.at("field"), "phi_c");
  EXPECT_NE(doc.at("error").get<std::string>().find("phi_c"), std::string::npos);
}

TEST_F(ServerFixture, UnsettledBracketsAreMarkedAndClassifiedRunsStayOutOfTheFluxCollapse) {
  start();
  const double H = 100.0, f_c = model_fc(0.85, H);
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"f", {0.0, 0.9 * f_c, 1.2 * f_c, 1.5 * f_c, 2.0 * f_c}}});
  const auto worker = store().register_worker("test", ::getpid());
  while (auto lease = store().claim(worker, 60.0)) {
    json result = synthetic_result(json::parse(lease->scene_json));
    const double f = json::parse(lease->scene_json).at("f");
    if (f > 0.0 && f < f_c) {  // f_low: stopped by max_time with Q still falling
      result["status"] = "unsettled";
      result["stop_reason"] = "max_time";
      result["Q"] = 0.5 * ja::flux_threshold(H);
      result["drift"] = -0.1;
    }
    if (f > 1.9 * f_c) result["stop_reason"] = "classified";  // a side, not a measurement
    store().complete(lease->job_id, lease->token, result.dump());
  }
  const auto fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("series").at(0);
  EXPECT_EQ(fc.at("state"), "bracketed");
  ASSERT_EQ(fc.at("unsettled").size(), 1u);
  EXPECT_EQ(fc.at("unsettled").at(0), fc.at("f_low"));
  const auto collapse = get_json("/v1/sweeps/" + std::to_string(id) + "/collapse?phi_c=0.843");
  std::set<double> forces;
  for (const auto& row : collapse.at("flux_scaling").at("rows")) forces.insert(row.at("f").get<double>());
  EXPECT_TRUE(forces.contains(1.5 * f_c));
  EXPECT_FALSE(forces.contains(2.0 * f_c));  // classified: left out
  const auto flux = get_json("/v1/sweeps/" + std::to_string(id) + "/flux").at("series").at(0).at("points");
  bool listed = false;
  for (const auto& p : flux) listed = listed || p.at("stop_reason") == "classified";
  EXPECT_TRUE(listed);  // but still listed in /flux, and still brackets f_c
}

TEST_F(ServerFixture, AJammedRunCountsBelowWhateverItsWindowMean) {
  // A run that arrested near the end of its window: the jammed rule fired, but the window mean
  // still holds the decaying flow, above Q_th. The f_c rule counts it below.
  start();
  const double H = 100.0, f_c = model_fc(0.85, H);
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"f", {1.2 * f_c, 1.5 * f_c}}});
  const auto worker = store().register_worker("test", ::getpid());
  while (auto lease = store().claim(worker, 60.0)) {
    json result = synthetic_result(json::parse(lease->scene_json));
    if (json::parse(lease->scene_json).at("f").get<double>() < 1.3 * f_c) {
      result["status"] = "jammed";
      result["stop_reason"] = "jammed";
      result["Q"] = 2.0 * ja::flux_threshold(H);
    }
    store().complete(lease->job_id, lease->token, result.dump());
  }
  const auto fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("series").at(0);
  EXPECT_EQ(fc.at("state"), "bracketed");
  EXPECT_DOUBLE_EQ(fc.at("f_low").get<double>(), 1.2 * f_c);
  EXPECT_DOUBLE_EQ(fc.at("f_c").get<double>(), 1.5 * f_c);
}

TEST_F(ServerFixture, AGridOverFreshSeedsGivesTheCollapseItsF50) {
  // Each seed's own threshold force lies a few per cent from the model's: a band over seeds.
  start();
  const double H = 100.0, f_c = model_fc(0.85, H);
  std::vector<double> forces;
  for (int k = 0; k < 6; ++k) forces.push_back(f_c * std::exp(0.06 * (k - 2.5)));
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"f", forces}, {"seeds", {1, 2, 3, 4, 5, 6}}});
  const auto worker = store().register_worker("test", ::getpid());
  while (auto lease = store().claim(worker, 60.0)) {
    const json scene = json::parse(lease->scene_json);
    json result = synthetic_result(scene);
    const double seed_fc = f_c * std::exp(0.05 * (scene.at("seed").get<double>() - 3.5));
    const bool flows = scene.at("f").get<double>() > seed_fc;
    result["status"] = flows ? "flowing" : "jammed";
    result["stop_reason"] = flows ? "steady" : "jammed";
    result["Q"] = flows ? 3.0 * ja::flux_threshold(H) : 0.0;
    store().complete(lease->job_id, lease->token, result.dump());
  }
  const auto fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("series").at(0);
  const auto& critical = fc.at("critical_force");
  ASSERT_EQ(critical.at("rule"), "f50") << fc.dump();
  EXPECT_DOUBLE_EQ(critical.at("f_c").get<double>(), fc.at("f50").at("f_c").get<double>());
  EXPECT_LT(critical.at("ci_low").get<double>(), f_c);
  EXPECT_GT(critical.at("ci_high").get<double>(), f_c);
  const auto collapse = get_json("/v1/sweeps/" + std::to_string(id) + "/collapse?phi_c=0.843");
  const auto& row = collapse.at("fc_scaling").at("rows").at(0);
  EXPECT_EQ(row.at("f_c_rule"), "f50");
  EXPECT_DOUBLE_EQ(row.at("f_c").get<double>(), critical.at("f_c").get<double>());
  EXPECT_DOUBLE_EQ(row.at("f_c_ci_low").get<double>(), critical.at("ci_low").get<double>());
  EXPECT_NEAR(row.at("fc_H").get<double>(), H * critical.at("f_c").get<double>(), 1e-12);
}
