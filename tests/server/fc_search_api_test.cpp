// jamflow-server integration tests of the fc_search: the f50 design and the bisection on the
// synthetic material and a real small scene, the driver's rounds, and every option's behaviour.
#include "server_fixture.hpp"

using namespace jamflow::test;  // NOLINT(google-build-using-namespace): the fixture's names

TEST_F(ServerFixture, FcSearchConvergesOnSyntheticModel) {
  start(std::nullopt, 10000, std::chrono::milliseconds(20));
  const json request = {{"name", "search"},
                        {"phi0", {0.85, 0.86}},
                        {"H", {100, 200}},
                        {"fc_search", {{"rel_tol", 0.03}, {"mu_s", 0.15}, {"placement", "interpolate"}}},
                        {"defaults", {{"L", 20}}}};
  auto res = client().Post("/v1/sweeps", request.dump(), "application/json");
  ASSERT_EQ(res->status, 201) << res->body;
  const auto body = json::parse(res->body);
  EXPECT_EQ(body.at("kind"), "fc_search");
  EXPECT_EQ(body.at("jobs"), 4);  // the f = 0 pressure jobs
  const std::string id = std::to_string(body.at("id").get<std::int64_t>());

  json search;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < deadline) {
    work_all();
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    search = get_json("/v1/sweeps/" + id + "/fc").at("search");
    if (search.at("state") != "running") break;
  }
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("placement"), "interpolate");
  ASSERT_EQ(search.at("series").size(), 4u);
  for (const auto& s : search.at("series")) {
    const double phi0 = s.at("phi0"), H = s.at("H");
    const double lo = s.at("f_low"), hi = s.at("f_high");
    EXPECT_FALSE(s.at("interpolated").get<bool>());  // converged: no round to place
    EXPECT_LT((hi - lo) / hi, 0.03);
    EXPECT_LE(model_Q(phi0, H, lo), 1e-4 * H * H);
    EXPECT_GT(model_Q(phi0, H, hi), 1e-4 * H * H);
    EXPECT_NEAR(s.at("Pi").get<double>(), model_Pi(phi0), 1e-12);
    EXPECT_EQ(s.at("f_c"), hi);
  }
  EXPECT_LT(search.at("jobs_used").get<int>(), search.at("uniform_grid_jobs").get<int>());
  EXPECT_GT(search.at("particle_steps_used").get<int>(), 0);
  // Interpolated or not, every force lies on the bisection's lattice of the series' first
  // bracket [A, B] (its first two forced jobs): A (B/A)^(j/64), j whole (factor 2, rel_tol 0.03:
  // cells of 4^(1/64)); expansions step by the factor, 32 cells.
  std::map<std::pair<double, double>, std::vector<std::pair<std::int64_t, double>>> forced_jobs;
  const json all_jobs = get_json("/v1/sweeps/" + id + "/jobs");  // by name: the loop walks it
  for (const auto& job : all_jobs.at("jobs")) {
    if (job.at("f").get<double>() > 0.0) {
      forced_jobs[{job.at("phi0").get<double>(), job.at("H").get<double>()}].emplace_back(job.at("job_id"),
                                                                                          job.at("f"));
    }
  }
  ASSERT_EQ(forced_jobs.size(), 4u);
  for (auto& [series, jobs] : forced_jobs) {
    std::sort(jobs.begin(), jobs.end());
    ASSERT_GE(jobs.size(), 3u);
    const double A = std::min(jobs[0].second, jobs[1].second), B = std::max(jobs[0].second, jobs[1].second);
    for (const auto& [job_id, f] : jobs) {
      const double j = std::log(f / A) / std::log(B / A) * 64.0;
      EXPECT_NEAR(j, std::round(j), 1e-6)
          << "job " << job_id << " f " << f << " of " << series.first << ", " << series.second;
    }
  }
  // The parent sweep counts its children's jobs; the list shows the parent only.
  const auto sweep = get_json("/v1/sweeps/" + id);
  EXPECT_EQ(sweep.at("kind"), "fc_search");
  EXPECT_FALSE(sweep.at("children").empty());
  EXPECT_EQ(sweep.at("counts").at("total"), search.at("jobs_used"));
  EXPECT_EQ(get_json("/v1/sweeps").at("sweeps").size(), 1u);
  // The jobs listing holds the parent's and every child's jobs, each once, all done.
  std::set<std::int64_t> expected;
  for (const auto& job : store().sweep_jobs(std::stoll(id))) expected.insert(job.id);
  for (const auto& child : sweep.at("children")) {
    for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) expected.insert(job.id);
  }
  const auto listed = get_json("/v1/sweeps/" + id + "/jobs").at("jobs");
  std::set<std::int64_t> listed_ids;
  for (const auto& job : listed) {
    listed_ids.insert(job.at("job_id").get<std::int64_t>());
    EXPECT_EQ(job.at("state"), "done") << job.dump();
  }
  EXPECT_EQ(listed.size(), listed_ids.size());
  EXPECT_EQ(listed_ids, expected);
  EXPECT_GT(listed_ids.size(), 4u);  // more than the parent's four f = 0 jobs
  // The plain fc table agrees with the search.
  const auto fc = get_json("/v1/sweeps/" + id + "/fc");
  for (const auto& s : fc.at("series")) EXPECT_EQ(s.at("state"), "bracketed");
  // Nothing more to submit.
  EXPECT_EQ(m_server->search_pass(), 0);
}

TEST_F(ServerFixture, FcSearchConvergesOnARealSmallScene) {
  // 74 disks between plates 10 apart: each run takes a fraction of a second. Its f_c came out
  // near 2e-4 (by hand with jamflow-worker run); in so small a system the jammed Q noise is
  // close to Q_th = 0.01, so only the order of magnitude is asserted: this checks the loop.
  start(std::nullopt, 10000, std::chrono::milliseconds(20));
  const json request = {{"name", "real"},
                        {"phi0", {0.87}},
                        {"H", {10}},
                        {"fc_search", {{"rel_tol", 0.1}}},
                        {"defaults", {{"L", 10}, {"prep_time", 50}, {"max_time", 300}}}};
  const auto id = std::to_string(post_sweep(request));
  json search;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(40);
  while (std::chrono::steady_clock::now() < deadline) {
    simulate_all();
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
    search = get_json("/v1/sweeps/" + id + "/fc").at("search");
    if (search.at("state") != "running") break;
  }
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  const auto& s = search.at("series").at(0);
  std::cout << "real-scene search: " << search.dump() << std::endl;
  EXPECT_GT(s.at("Pi").get<double>(), 0.0);
  const double lo = s.at("f_low"), hi = s.at("f_high");
  EXPECT_LT((hi - lo) / hi, 0.1);
  EXPECT_GT(hi, 3e-5);
  EXPECT_LT(hi, 3e-3);
  EXPECT_LT(search.at("jobs_used").get<int>(), search.at("uniform_grid_jobs").get<int>());
  // particle_steps_used counts the family's preparation once: every job of the search is of one
  // family and its result counts the preparation it started from (preparation_particle_steps:
  // the steps before the switch, N (steps - production steps)).
  std::int64_t after_switch = 0, preparation = -1, summed = 0;
  const json listing = get_json("/v1/sweeps/" + id + "/jobs");  // by name: the loop walks it
  for (const auto& row : listing.at("jobs")) {
    const json result = get_json("/v1/jobs/" + std::to_string(row.at("job_id").get<std::int64_t>())).at("result");
    const std::int64_t steps = result.at("particle_steps"), prep = result.at("preparation_particle_steps");
    const double production_steps = result.at("production_time").get<double>() / 0.05;
    EXPECT_NEAR(static_cast<double>(steps - prep), result.at("N").get<double>() * production_steps, 1.0);
    if (preparation >= 0) {
      EXPECT_EQ(prep, preparation);  // one family, one preparation
    }
    preparation = prep;
    after_switch += steps - prep;
    summed += steps;
  }
  EXPECT_GT(preparation, 0);
  EXPECT_EQ(search.at("particle_steps_used").get<std::int64_t>(), after_switch + preparation);
  EXPECT_LT(search.at("particle_steps_used").get<std::int64_t>(), summed);
}

// An f50 search on a synthetic band: each seed's threshold is f_50 exp(w z), z logistic from the
// seed, so a run's side is a coin flip near f_50 and every seed is an independent sample.
TEST_F(ServerFixture, FcSearchF50ConvergesOnFreshSeedsAndListsEveryRun) {
  start();
  const double H = 100.0, f50 = 1.2 * model_fc(0.85, H), w = 0.05;
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"fc_search", {{"ci", 0.15}}}});
  auto side_of_seed = [&](const json& scene, json& result) {
    const double f = scene.at("f");
    if (f == 0.0) return;
    const auto seed = scene.at("seed").get<std::uint64_t>();
    const double u = (static_cast<double>((seed * 2654435761ULL) % 1000003ULL) + 0.5) / 1000003.0;
    const double threshold = f50 * std::exp(w * std::log(u / (1.0 - u)));
    const bool flows = f > threshold;
    result["status"] = flows ? "flowing" : "jammed";
    result["Q"] = flows ? 3.0 * ja::flux_threshold(H) : 0.0;
  };
  int rounds = 0;
  for (; rounds < 200; ++rounds) {
    work_all_with(side_of_seed);
    if (m_server->search_pass() == 0 && store().metrics().jobs.queued == 0) break;
  }
  const json fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc");
  const json search = fc.at("search");
  ASSERT_EQ(search.at("method"), "f50") << search.dump();
  EXPECT_EQ(search.at("state"), "converged") << search.dump();
  EXPECT_NE(search.at("rule").get<std::string>().find("f_50"), std::string::npos);
  const json s = search.at("series").at(0);
  EXPECT_EQ(s.at("state"), "converged") << s.at("reason");
  EXPECT_LE(s.at("half_width").get<double>(), 0.15);
  EXPECT_LE(s.at("ci_low").get<double>(), f50);
  EXPECT_GE(s.at("ci_high").get<double>(), f50);
  // Every forced run listed with its seed and side, no seed twice, the f = 0 job on the pool's first.
  std::set<std::uint64_t> seeds;
  int above = 0;
  for (const auto& run : s.at("samples")) {
    seeds.insert(run.at("seed").get<std::uint64_t>());
    above += run.at("side") == "above";
    EXPECT_GT(run.at("f").get<double>(), 0.0);
  }
  EXPECT_EQ(seeds.size(), s.at("samples").size());
  EXPECT_EQ(s.at("runs").get<std::size_t>(), seeds.size());
  EXPECT_EQ(s.at("seeds").get<std::size_t>(), seeds.size());
  EXPECT_EQ(s.at("flowing"), above);
  EXPECT_GT(above, 0);
  EXPECT_LT(above, static_cast<int>(seeds.size()));
  EXPECT_EQ(search.at("jobs_used").get<std::size_t>(), seeds.size() + 1);
  // The same runs as a grid sweep would analyse them: the grid's f50 is the same estimator.
  EXPECT_TRUE(fc.at("series").at(0).contains("f50"));
  // Every run below arrested (the H = 50 regime): the steady Q of the flowing ones says nothing.
  EXPECT_EQ(s.at("steady_Q_runs"), 0);
  EXPECT_TRUE(s.at("Q_slope").is_null());
}

// Where the flow is continuous through Q_th (H = 100: runs flow steadily below it), a run's
// steady Q near Q_th enters the estimate: ln(Q/Q_th) = b (ln f - ln f_50) + b w eps(seed). The
// search that reads it converges on the true f_50 with no more runs than one that reads only the
// same runs' sides (their Q hidden as classified answers), and finds b's order.
TEST_F(ServerFixture, FcSearchF50ReadsTheSteadyQNearTheThreshold) {
  const double H = 100.0, b = 3.0, w = 0.08;
  const double f50 = 1.2 * model_fc(0.85, H);
  auto converge = [&](bool report_Q) {
    start();
    const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"fc_search", {{"ci", 0.1}}}});
    auto material = [&](const json& scene, json& result) {
      const double f = scene.at("f");
      if (f == 0.0) return;
      const auto seed = scene.at("seed").get<std::uint64_t>();
      const double u = (static_cast<double>((seed * 2654435761ULL) % 1000003ULL) + 0.5) / 1000003.0;
      const double Q = ja::flux_threshold(H) * std::exp(b * (std::log(f / f50) + w * std::log(u / (1.0 - u))));
      result["Q"] = Q;
      result["status"] = Q > ja::flux_threshold(H) ? "flowing" : "below_threshold";
      if (!report_Q) result["stop_reason"] = "classified";
    };
    for (int rounds = 0; rounds < 200; ++rounds) {
      work_all_with(material);
      if (m_server->search_pass() == 0 && store().metrics().jobs.queued == 0) break;
    }
    const json s = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("series").at(0);
    m_instance.reset();
    m_worker = 0;
    return s;
  };
  const json with_Q = converge(true);
  const json sides = converge(false);
  for (const json& s : {with_Q, sides}) {
    EXPECT_EQ(s.at("state"), "converged") << s.at("reason");
    EXPECT_LE(s.at("ci_low").get<double>(), f50) << s.dump();
    EXPECT_GE(s.at("ci_high").get<double>(), f50) << s.dump();
  }
  EXPECT_GT(with_Q.at("steady_Q_runs").get<int>(), 0);
  EXPECT_EQ(sides.at("steady_Q_runs"), 0);
  // b is a nuisance parameter: runs within some 20 % of f_50 pin b w (the scatter) far better
  // than b itself (b came back 3.8 and 6.0 for a true 3 on two designs), so only its order is checked.
  EXPECT_GT(with_Q.at("Q_slope").get<double>(), b / 3.0);
  EXPECT_LT(with_Q.at("Q_slope").get<double>(), 3.0 * b);
  EXPECT_LE(with_Q.at("runs").get<int>(), sides.at("runs").get<int>());
}

TEST_F(ServerFixture, FcSearchF50RefusesWhatItDoesNotTake) {
  start();
  const auto before = footprint();
  auto refused = [&](const json& request, const std::string& field, const std::string& words) {
    auto res = client().Post("/v1/sweeps", request.dump(), "application/json");
    ASSERT_EQ(res->status, 400) << request.dump();
    const json error = json::parse(res->body);
    EXPECT_EQ(error.at("field"), field) << error.dump();
    EXPECT_NE(error.at("error").get<std::string>().find(words), std::string::npos) << error.dump();
  };
  const json base = {{"phi0", {0.85}}, {"H", {50}}};
  json r = base;
  r["fc_search"] = {{"ci", 0.001}};
  refused(r, "fc_search.ci", "[0.01, 1]");
  r["fc_search"] = {{"method", "f50"}, {"rel_tol", 0.05}};
  refused(r, "fc_search.rel_tol", "belongs to method \"bisection\"");
  r["fc_search"] = {{"method", "bisection"}, {"ci", 0.1}};
  refused(r, "fc_search.ci", "belongs to method \"f50\"");
  r["fc_search"] = {{"method", "newton"}};
  refused(r, "fc_search.method", "\"f50\" or \"bisection\"");
  r["fc_search"] = json::object();
  r["seeds"] = {7};
  refused(r, "seeds", "at least 2 seeds");
  r["seeds"] = {7, 7};
  refused(r, "seeds", "distinct");
  EXPECT_EQ(footprint(), before);
  // A pool of the user's seeds: the f = 0 job runs on its first.
  r["seeds"] = {1001, 1002, 1003};
  const auto id = post_sweep(r);
  const auto jobs = store().sweep_jobs(id);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(json::parse(jobs.at(0).scene_json).at("seed"), 1001);
}

TEST_F(ServerFixture, FcSearchStopsWhenCancelledAndFailsBelowJamming) {
  start();  // no driver thread: passes by hand
  const json request = {{"phi0", {0.83, 0.85}}, {"H", {100}}, {"fc_search", {{"method", "bisection"}}}};
  const auto id = post_sweep(request);
  EXPECT_EQ(m_server->search_pass(), 0);  // the f = 0 jobs are pending
  work_all();
  EXPECT_EQ(m_server->search_pass(), 2);  // the first bracket of phi0 = 0.85 only
  auto search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  EXPECT_EQ(search.at("state"), "running");
  for (const auto& s : search.at("series")) {
    if (s.at("phi0") == 0.83) {
      EXPECT_EQ(s.at("state"), "failed");
      EXPECT_NE(s.at("reason").get<std::string>().find("below jamming"), std::string::npos);
    }
  }
  auto res = client().Delete(("/v1/sweeps/" + std::to_string(id)).c_str());
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body).at("cancelled"), 2);  // the child's two queued jobs
  EXPECT_EQ(m_server->search_pass(), 0);
  search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  EXPECT_EQ(search.at("state"), "cancelled");
}

// Issue 32, finding 2: every search's pass read every sweep (load_group listed them all), and
// GET /v1/sweeps loaded each group the same way: quadratic in the searches. Now a pass reads
// nothing while nothing changed (no worker alive), re-evaluates only the search whose job
// changed, and the list costs two queries whatever the store holds.
TEST_F(ServerFixture, SearchPassesAndTheSweepListCostQueriesIndependentOfTheSearches) {
  start();  // passes by hand
  constexpr int k_searches = 120;
  for (int k = 0; k < k_searches; ++k) {
    json phi0 = json::array();
    for (int i = 0; i < 10; ++i) phi0.push_back(0.85 + 0.00001 * (10 * k + i));
    post_sweep({{"name", "search " + std::to_string(k)}, {"phi0", phi0}, {"H", {100}}, {"fc_search", json::object()}});
  }
  auto& s = store();
  auto reads_of = [&](const std::function<void()>& work) {
    const std::int64_t before = s.read_count();
    work();
    return s.read_count() - before;
  };
  // Every f = 0 job pending: each search evaluated once, from its own group (root, children,
  // jobs), with the sweeps listed and the workers counted once for the pass.
  EXPECT_LE(reads_of([&] { EXPECT_EQ(m_server->search_pass(), 0); }), 2 + 3 * k_searches);
  EXPECT_EQ(reads_of([&] { EXPECT_EQ(m_server->search_pass(), 0); }), 0) << "an idle pass reads nothing";
  // One job of one search done: that search alone is evaluated again.
  const auto worker = s.register_worker("test", ::getpid());
  const auto lease = s.claim(worker, 60.0);
  ASSERT_TRUE(lease);
  ASSERT_EQ(s.complete(lease->job_id, lease->token, synthetic_result(json::parse(lease->scene_json)).dump()),
            jamflow::store::WriteOutcome::applied);
  EXPECT_LE(reads_of([&] { m_server->search_pass(); }), 8) << "list, metrics, and one search's group";
  m_server->search_pass();  // that search once more: it made a child sweep
  // A worker alive (it could age out): a pass lists, but evaluates nothing unchanged.
  EXPECT_EQ(reads_of([&] { EXPECT_EQ(m_server->search_pass(), 0); }), 2);
  json listed;
  EXPECT_EQ(reads_of([&] { listed = get_json("/v1/sweeps"); }), 2);
  ASSERT_EQ(listed.at("sweeps").size(), static_cast<std::size_t>(k_searches));
  EXPECT_EQ(listed.at("sweeps")[0].at("name"), "search " + std::to_string(k_searches - 1));
  EXPECT_EQ(listed.at("sweeps")[0].at("counts").at("total"), 10);
}

TEST_F(ServerFixture, FcSearchUsesEveryFreeWorkerAndTheClassifyRule) {
  start();  // passes by hand
  // Rounds after the first bracket (its two ends), until the search submits nothing more: the
  // widest round.
  auto widest_round_after_the_first = [&] {
    std::int64_t widest = 0;
    for (int round = 0; round < 40; ++round) {
      const auto submitted = m_server->search_pass();
      if (submitted == 0) break;
      if (round > 0) widest = std::max(widest, submitted);
      work_all();
    }
    return widest;
  };
  // forces_per_round 0: the free workers within a series (P-section).
  const auto id =
      post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"rel_tol", 0.01}, {"forces_per_round", 0}}}});
  work_all();                                     // the f = 0 job (one worker registered)
  store().register_worker("second", ::getpid());  // two workers alive, both free
  EXPECT_EQ(widest_round_after_the_first(), 2);   // two free workers: two forces per round, never more
  const auto search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("classify"), true);
  EXPECT_EQ(search.at("forces_per_round"), 0);
  // By default one force per series and round (bisection), so two series keep both workers busy.
  const auto two = post_sweep({{"phi0", {0.85, 0.86}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.01}}}});
  work_all();
  EXPECT_EQ(widest_round_after_the_first(), 2);
  const auto two_search = get_json("/v1/sweeps/" + std::to_string(two) + "/fc").at("search");
  ASSERT_EQ(two_search.at("state"), "converged") << two_search.dump(2);
  EXPECT_TRUE(two_search.at("forces_per_round").is_null());
  post_sweep({{"phi0", {0.87}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.01}}}});
  work_all();
  EXPECT_EQ(widest_round_after_the_first(), 1);  // one series: bisection, whatever the free workers
  // The scenes a search submits, from its child sweeps. The sweep document is held by name: a
  // range-for over get_json(...).at("children") would walk a temporary already destroyed.
  auto child_scenes = [&](std::int64_t sweep_id) {
    std::vector<json> scenes;
    const json sweep = get_json("/v1/sweeps/" + std::to_string(sweep_id));
    for (const auto& child : sweep.at("children")) {
      for (const auto& job : store().sweep_jobs(child.get<std::int64_t>()))
        scenes.push_back(json::parse(job.scene_json));
    }
    return scenes;
  };
  const auto forced = child_scenes(id);
  EXPECT_GT(forced.size(), 2u);
  for (const auto& scene : forced) EXPECT_EQ(scene.at("stop").at("rule"), "classify");

  // Today's search: the full steady rule, one force per round whatever the free workers.
  const auto old_id = post_sweep({{"phi0", {0.86}},
                                  {"H", {100}},
                                  {"fc_search", {{"rel_tol", 0.01}, {"classify", false}, {"forces_per_round", 1}}}});
  work_all();
  for (int round = 0; round < 40; ++round) {
    const auto submitted = m_server->search_pass();
    if (submitted == 0) break;
    EXPECT_EQ(submitted, round == 0 ? 2 : 1);  // the first bracket's two ends, then one at a time
    work_all();
  }
  const auto old_forced = child_scenes(old_id);
  EXPECT_GT(old_forced.size(), 2u);
  for (const auto& scene : old_forced) EXPECT_EQ(scene.at("stop").at("rule"), "steady");
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(old_id) + "/fc").at("search").at("state"), "converged");
  auto res = client().Post("/v1/sweeps",
                           json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"forces_per_round", 17}}}}).dump(),
                           "application/json");
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(json::parse(res->body).at("field"), "fc_search.forces_per_round");
  res = client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"classify", 1}}}}).dump(),
                      "application/json");
  EXPECT_EQ(json::parse(res->body).at("field"), "fc_search.classify");
  res = client().Post("/v1/sweeps",
                      json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"placement", "golden"}}}}).dump(),
                      "application/json");
  EXPECT_EQ(res->status, 400);
  const auto refused = json::parse(res->body);
  EXPECT_EQ(refused.at("field"), "fc_search.placement");
  EXPECT_NE(refused.at("error").get<std::string>().find("\"interpolate\" or \"bisect\""), std::string::npos);
}

TEST_F(ServerFixture, FcSearchLearnsMuSFromASeriesThatConverged) {
  // The request's mu_s = 0.3 is three times the material's 0.1: a first bracket from it
  // (f_est/2 to 2 f_est) lies wholly above f_c. phi0 = 0.85 runs first (the 0.86 jobs are held
  // running); once it converged, 0.86's first bracket comes from the mu_s it measured.
  start();
  const auto id = post_sweep({{"phi0", {0.85, 0.86}}, {"H", {100}}, {"fc_search", {{"rel_tol", 0.05}, {"mu_s", 0.3}}}});
  const auto worker = store().register_worker("selective", ::getpid());
  std::vector<jamflow::store::Lease> held;
  auto work_only = [&](double phi0) {
    while (auto lease = store().claim(worker, 600.0)) {
      const json scene = json::parse(lease->scene_json);
      if (scene.at("phi0").get<double>() == phi0) {
        store().complete(lease->job_id, lease->token, synthetic_result(scene).dump());
      } else {
        held.push_back(*lease);
      }
    }
  };
  for (int round = 0; round < 30; ++round) {
    work_only(0.85);
    if (m_server->search_pass() == 0) break;
  }
  json search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  ASSERT_EQ(search.at("series").at(0).at("state"), "converged") << search.dump(2);
  ASSERT_TRUE(search.at("mu_s_learned").is_number());
  const double learned = search.at("mu_s_learned");
  EXPECT_NEAR(learned, k_mu_s, 0.2 * k_mu_s);  // the threshold f_c lies a little above onset
  for (const auto& lease : held) {
    store().complete(lease.job_id, lease.token, synthetic_result(json::parse(lease.scene_json)).dump());
  }
  // 0.86's first bracket is f_est/2 and 2 f_est with f_est from the learned mu_s.
  const double estimate = ja::continuum_fc(learned, model_Pi(0.86), 0.86, 100.0);
  EXPECT_EQ(m_server->search_pass(), 2);
  std::set<double> submitted;
  const json sweep = get_json("/v1/sweeps/" + std::to_string(id));  // held: children refers into it
  for (const auto& child : sweep.at("children")) {
    for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) {
      const json scene = json::parse(job.scene_json);
      if (scene.at("phi0").get<double>() == 0.86) submitted.insert(scene.at("f").get<double>());
    }
  }
  ASSERT_EQ(submitted.size(), 2u);
  EXPECT_NEAR(*submitted.begin(), estimate / 2.0, 1e-12 * estimate);
  EXPECT_NEAR(*submitted.rbegin(), estimate * 2.0, 1e-12 * estimate);
  // Its first bracket holds the material's threshold crossing; the request's would not have.
  EXPECT_LE(model_Q(0.86, 100.0, estimate / 2.0), ja::flux_threshold(100.0));
  EXPECT_GT(model_Q(0.86, 100.0, estimate * 2.0), ja::flux_threshold(100.0));
  EXPECT_GT(model_Q(0.86, 100.0, ja::continuum_fc(0.3, model_Pi(0.86), 0.86, 100.0) / 2.0), ja::flux_threshold(100.0));
}

TEST_F(ServerFixture, FcSearchOnsetProbesRunToTheSteadyRuleAndPlaceForcesInItsInterval) {
  // onset: true. Search jobs take the classify rule (their Q is no measurement: the synthetic
  // worker reports them classified), so the onset fit gets its points from at most two probes,
  // run to the steady rule above the bracket; once it has them, a round's forces lie inside its
  // interval, and the bracket still holds the model's crossing.
  start();
  const double H = 100.0;
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"fc_search", {{"rel_tol", 0.02}, {"onset", true}}}});
  const auto worker = store().register_worker("test", ::getpid());
  store().register_worker("second", ::getpid());
  int probes = 0;
  bool placed = false;
  std::set<double> classified_f;
  auto work = [&] {
    while (auto lease = store().claim(worker, 60.0)) {
      const json scene = json::parse(lease->scene_json);
      json result = synthetic_result(scene);
      const std::string rule = scene.contains("stop") ? scene.at("stop").at("rule").get<std::string>() : "steady";
      const double f = scene.at("f").get<double>();
      if (rule == "classify") {
        result["stop_reason"] = "classified";
        classified_f.insert(f);
      }
      // A steady run at a force already classified is the confirmation of f_c, not a probe.
      if (rule == "steady" && f > 0.0 && !classified_f.contains(f)) ++probes;
      store().complete(lease->job_id, lease->token, result.dump());
    }
  };
  work();
  json search;
  for (int round = 0; round < 30; ++round) {
    // What the next pass submits (the series runs: no job pending).
    search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
    placed = placed || search.at("series").at(0).at("onset_placed").get<bool>();
    for (double f : search.at("series").at(0).at("onset_probes")) {
      EXPECT_GT(f, search.at("series").at(0).at("f_high").get<double>());  // probes lie above the bracket
    }
    if (m_server->search_pass() == 0) break;
    work();
  }
  search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("onset"), true);
  const auto& s = search.at("series").at(0);
  const double lo = s.at("f_low"), hi = s.at("f_high");
  EXPECT_LE(model_Q(0.85, H, lo), ja::flux_threshold(H));
  EXPECT_GT(model_Q(0.85, H, hi), ja::flux_threshold(H));
  EXPECT_GE(probes, 1);
  EXPECT_LE(probes, 2);
  const auto& onset = s.at("onset");
  ASSERT_EQ(onset.at("ok"), true) << onset.dump();
  EXPECT_GE(onset.at("points").get<int>(), 2);
  EXPECT_LE(onset.at("f_low").get<double>(), hi);  // the interval meets the bracket
  EXPECT_GE(onset.at("f_high").get<double>(), lo);
  EXPECT_TRUE(placed);
  // The option is validated by name.
  auto res =
      client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"onset", "yes"}}}}).dump(),
                    "application/json");
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(json::parse(res->body).at("field"), "fc_search.onset");
}

// Every misclassification measured was an early "above" on a run that arrested later. Here the
// classify rule says "above" from F0 up while the full steady rule arrests up to 1.3 F0: with
// confirm_f_c (the default) each converged f_high the classify rule answered runs once more to
// the steady rule, and the search goes on from that side until its bracket holds the full
// rule's crossing; without it, f_c rests on the early answers and lies below 1.3 F0.
TEST_F(ServerFixture, FcSearchConfirmsAClassifiedFcWithTheFullRule) {
  start();
  const double H = 100.0, F0 = 1.2 * model_fc(0.85, H), full_crossing = 1.3 * F0;
  const double Q_th = ja::flux_threshold(H);
  const auto worker = store().register_worker("test", ::getpid());
  auto work = [&] {
    while (auto lease = store().claim(worker, 60.0)) {
      const json scene = json::parse(lease->scene_json);
      json result = synthetic_result(scene);
      const double f = scene.at("f").get<double>();
      const std::string rule = scene.contains("stop") ? scene.at("stop").at("rule").get<std::string>() : "steady";
      // stop_on "below" (the round that closes the bracket): an early "above" is not an
      // answer; the run goes on to the full rule.
      const bool below_only = rule == "classify" && scene.at("stop").value("stop_on", std::string()) == "below";
      if (f > 0.0 && rule == "classify" && !(below_only && f > F0)) {
        const bool above = f > F0;
        result["stop_reason"] = "classified";
        result["status"] = above ? "flowing" : "below_threshold";
        result["Q"] = above ? 3.0 * Q_th : 0.5 * Q_th;
      } else if (f > 0.0) {
        const bool above = f > full_crossing;
        result["stop_reason"] = above ? "steady" : "jammed";
        result["status"] = above ? "flowing" : "jammed";
        result["Q"] = above ? 3.0 * Q_th : 0.0;
      }
      store().complete(lease->job_id, lease->token, result.dump());
    }
  };
  auto search_to_the_end = [&](std::int64_t id, int& confirmations) {
    work();
    json search;
    for (int round = 0; round < 60; ++round) {
      search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
      if (!search.at("series").at(0).at("confirming").empty()) ++confirmations;
      if (m_server->search_pass() == 0) break;
      work();
    }
    return get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  };
  int confirmations = 0;
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {H}}, {"fc_search", {{"rel_tol", 0.05}}}});
  const json search = search_to_the_end(id, confirmations);
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("confirm_f_c"), true);
  const auto& s = search.at("series").at(0);
  EXPECT_TRUE(s.at("confirming").empty());
  const double lo = s.at("f_low"), hi = s.at("f_high");
  EXPECT_LE(lo, full_crossing);  // the full rule's crossing, not the classify rule's
  EXPECT_GT(hi, full_crossing);
  EXPECT_LE(hi / lo, 1.05 + 1e-12);
  EXPECT_GE(confirmations, 1);
  // flowing_fit reads each force once: a confirmation's answer replaces the classified run's.
  std::set<double> forced;
  const json search_jobs = get_json("/v1/sweeps/" + std::to_string(id) + "/jobs");
  for (const auto& job : search_jobs.at("jobs")) {
    if (job.at("f").get<double>() > 0.0) forced.insert(job.at("f").get<double>());
  }
  EXPECT_LT(forced.size(), search_jobs.at("jobs").size() - 1);  // some force ran twice
  EXPECT_EQ(s.at("flowing_fit").at("runs").get<std::size_t>(), forced.size()) << s.at("flowing_fit").dump();
  // f_c rests on a full-rule run at f_high: a confirmation (steady rule) or a run of the round
  // that closed the bracket (classify with stop_on "below", which an "above" does not end).
  bool f_high_ran_full = false;
  int final_round_jobs = 0;
  auto stop_on_below = [](const json& scene) { return scene.at("stop").value("stop_on", std::string()) == "below"; };
  const json sweep = get_json("/v1/sweeps/" + std::to_string(id));
  for (const auto& child : sweep.at("children")) {
    for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) {
      const json scene = json::parse(job.scene_json);
      if (stop_on_below(scene)) ++final_round_jobs;
      const bool full_rule = scene.at("stop").at("rule") == "steady" ||
                             (stop_on_below(scene) && json::parse(job.result_json).at("stop_reason") != "classified");
      if (scene.at("f").get<double>() == hi && full_rule) f_high_ran_full = true;
    }
  }
  EXPECT_TRUE(f_high_ran_full);
  EXPECT_GE(final_round_jobs, 1);
  // A force whose closing-round run the steady rule ended is never confirmed: no second,
  // steady-rule job at it.
  std::set<double> full_in_closing_round, confirmed;
  for (const auto& child : sweep.at("children")) {
    for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) {
      const json scene = json::parse(job.scene_json);
      const double f = scene.at("f").get<double>();
      if (stop_on_below(scene) && json::parse(job.result_json).at("stop_reason") != "classified") {
        full_in_closing_round.insert(f);
      }
      if (f > 0.0 && scene.at("stop").at("rule") == "steady") confirmed.insert(f);
    }
  }
  EXPECT_FALSE(full_in_closing_round.empty());
  for (double f : full_in_closing_round) EXPECT_FALSE(confirmed.contains(f)) << f;

  // confirm_f_c false (another seed, so no scene is shared): f_c rests on the early answers,
  // the classify rule's crossing below 1.3 F0.
  int none = 0;
  const auto trusting = post_sweep(
      {{"phi0", {0.85}}, {"H", {H}}, {"seeds", {2}}, {"fc_search", {{"rel_tol", 0.05}, {"confirm_f_c", false}}}});
  const json trusted = search_to_the_end(trusting, none);
  ASSERT_EQ(trusted.at("state"), "converged") << trusted.dump(2);
  EXPECT_EQ(trusted.at("confirm_f_c"), false);
  EXPECT_EQ(none, 0);
  const double trusted_hi = trusted.at("series").at(0).at("f_high");
  EXPECT_GT(trusted_hi, F0);
  EXPECT_LT(trusted_hi, full_crossing);
  const json trusting_sweep = get_json("/v1/sweeps/" + std::to_string(trusting));
  for (const auto& child : trusting_sweep.at("children")) {
    for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) {
      EXPECT_FALSE(stop_on_below(json::parse(job.scene_json))) << job.scene_json;  // nothing to confirm
    }
  }
  auto res =
      client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"confirm_f_c", 1}}}}).dump(),
                    "application/json");
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(json::parse(res->body).at("field"), "fc_search.confirm_f_c");
}

// extend_unsettled (the default): a converged bracket end resting on an unsettled run (max_time
// while Q still drifted) runs on as the same scene to twice its max_time with the full steady
// rule, and that answer replaces the unsettled one. Here the runs within 6 % above the
// synthetic threshold force drift at max_time = 1e5; run longer they settle (flowing) in the
// first search and arrest in the second, which moves its bracket up past them.
TEST_F(ServerFixture, FcSearchExtendsAnUnsettledBracketEnd) {
  start();  // passes by hand
  auto threshold_force = [](double phi0, double H) {
    return model_fc(phi0, H) * (1.0 + std::sqrt(1e-4 / (k_alpha * std::sqrt(phi0 - k_phi_c))));
  };
  auto run = [&](double phi0, bool arrests_when_longer) {
    const auto id = post_sweep({{"phi0", {phi0}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.01}}}});
    const double window_low = threshold_force(phi0, 50), window_high = 1.06 * window_low;
    int extensions = 0;
    bool saw_extending = false;
    auto finish_all = [&] {
      work_all_with([&](const json& scene, json& result) {
        const double f = scene.at("f"), max_time = scene.at("max_time");
        result["production_time"] = 5000.0;
        if (f > window_low && f < window_high) {
          if (max_time <= 1e5) {
            result["status"] = "unsettled";
            result["stop_reason"] = "max_time";
            result["drift"] = 0.2;
            result["production_time"] = max_time;
          } else {
            ++extensions;
            EXPECT_EQ(max_time, 2e5);
            EXPECT_EQ(scene.at("stop").at("rule"), "steady");
            result["production_time"] = 1.5e5;
            if (arrests_when_longer) {
              result["Q"] = 0.0;
              result["status"] = "jammed";
              result["stop_reason"] = "jammed";
            }
          }
        }
      });
    };
    finish_all();  // the f = 0 job
    int passes = 0;
    for (; passes < 100 && m_server->search_pass() > 0; ++passes) {
      const json series = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("series").at(0);
      if (!series.at("extending").empty()) {
        saw_extending = true;
        EXPECT_EQ(series.at("state"), "waiting");
        EXPECT_EQ(series.at("extending").at(0).at("max_time"), 2e5);
      }
      finish_all();
    }
    EXPECT_LT(passes, 100) << "the search kept submitting";
    const json fc = get_json("/v1/sweeps/" + std::to_string(id) + "/fc");
    const json& search = fc.at("search");
    EXPECT_EQ(search.at("extend_unsettled"), true);
    EXPECT_TRUE(saw_extending);
    EXPECT_GT(extensions, 0);
    // The f_c table outside the search reads the same answers: the extension, not the
    // unsettled run it ran on.
    const json& table = fc.at("series").at(0);
    EXPECT_EQ(table.at("f_low"), search.at("series").at(0).at("f_low"));
    EXPECT_EQ(table.at("f_high"), search.at("series").at(0).at("f_high"));
    EXPECT_TRUE(table.at("unsettled").empty()) << table.dump();
    return search.at("series").at(0);
  };
  const json settled = run(0.86, false);
  ASSERT_EQ(settled.at("state"), "converged") << settled.dump(2);
  EXPECT_TRUE(settled.at("unsettled").empty()) << settled.dump(2);  // the extension answers f_high now
  EXPECT_GT(settled.at("f_high").get<double>(), threshold_force(0.86, 50));
  EXPECT_LT(settled.at("f_high").get<double>(), 1.06 * threshold_force(0.86, 50));
  const json moved = run(0.87, true);
  ASSERT_EQ(moved.at("state"), "converged") << moved.dump(2);
  EXPECT_TRUE(moved.at("unsettled").empty()) << moved.dump(2);
  // Every force of the drifting band arrested when run longer: f_c is past it.
  EXPECT_GE(moved.at("f_high").get<double>(), 1.06 * threshold_force(0.87, 50));
  EXPECT_GT(moved.at("f_low").get<double>(), threshold_force(0.87, 50));

  auto res = client().Post("/v1/sweeps",
                           json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"extend_unsettled", 0}}}}).dump(),
                           "application/json");
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(json::parse(res->body).at("field"), "fc_search.extend_unsettled");
}

// /fc says how the round in flight was placed: interpolated and final_round come from the child
// sweep's force entries of the queued forces, so a poll between rounds (state waiting) sees
// them, not only the instant of placement (state run).
TEST_F(ServerFixture, FcSearchReportsHowTheRoundInFlightWasPlaced) {
  start();  // passes by hand
  struct Rounds {
    int all = 0, interpolated = 0, final = 0;
  };
  auto run = [&](double phi0, const char* placement) {
    const auto id =
        post_sweep({{"phi0", {phi0}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.01}, {"placement", placement}}}});
    Rounds rounds;
    work_all();  // the f = 0 job
    while (m_server->search_pass() > 0) {
      ++rounds.all;
      const json series = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("series").at(0);
      EXPECT_EQ(series.at("state"), "waiting");
      if (series.at("interpolated").get<bool>()) ++rounds.interpolated;
      if (series.at("final_round").get<bool>()) {
        ++rounds.final;
        // The closing round's queued jobs are the ones that run with stop_on "below".
        int closing = 0;
        // Held in a local: a range-for over get_json(...).at("children") would walk a destroyed temporary.
        const json sweep = get_json("/v1/sweeps/" + std::to_string(id));
        for (const auto& child : sweep.at("children")) {
          for (const auto& job : store().sweep_jobs(child.get<std::int64_t>())) {
            if (job.state != jamflow::store::JobState::queued) continue;
            if (json::parse(job.scene_json).at("stop").value("stop_on", std::string()) == "below") ++closing;
          }
        }
        EXPECT_GT(closing, 0);
      }
      work_all();
    }
    const json search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
    EXPECT_EQ(search.at("state"), "converged") << search.dump(2);
    EXPECT_FALSE(search.at("series").at(0).at("interpolated").get<bool>());  // converged: nothing in flight
    EXPECT_FALSE(search.at("series").at(0).at("final_round").get<bool>());
    return rounds;
  };
  const Rounds interpolated = run(0.86, "interpolate");
  EXPECT_GT(interpolated.all, 2);
  EXPECT_GT(interpolated.interpolated, 0);                 // the synthetic onset law puts the secant inside the bracket
  EXPECT_LT(interpolated.interpolated, interpolated.all);  // the first bracket is no interpolation
  const Rounds bisected = run(0.87, "bisect");
  EXPECT_EQ(bisected.interpolated, 0);
  EXPECT_GT(bisected.final, 0);  // the last bisection round closes the bracket on an "above"
}

// replicas K: once the bracket converged, each end runs K more times to the full steady rule
// with f moved up by 1..K units in the last place, and /fc reports the flowing fraction at each
// end (its own run first) with its Wilson interval. The replicas never move the bracket: here one
// replica of f_high is made to answer "below" (a coin flip, as at H = 50-100 near f_c).
TEST_F(ServerFixture, FcSearchReplicasReportTheFlowingFractionAtEachEndAndLeaveTheBracket) {
  start();  // passes by hand
  const auto plain = post_sweep({{"phi0", {0.86}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.03}}}});
  const auto id =
      post_sweep({{"phi0", {0.86}}, {"H", {50}}, {"seeds", {2}}, {"fc_search", {{"rel_tol", 0.03}, {"replicas", 2}}}});
  json series;
  for (int round = 0; round < 60; ++round) {
    work_all();
    m_server->search_pass();
    series = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("series").at(0);
    if (!series.at("replicating").empty()) break;
  }
  ASSERT_EQ(series.at("replicating").size(), 4u) << series.dump(2);
  EXPECT_EQ(series.at("state"), "waiting");  // the replicas are queued, and /fc says so
  EXPECT_TRUE(series.at("replicas").is_null());
  const double f_low = series.at("f_low"), f_high = series.at("f_high");
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> expected = {std::nextafter(f_low, inf), std::nextafter(std::nextafter(f_low, inf), inf),
                                        std::nextafter(f_high, inf), std::nextafter(std::nextafter(f_high, inf), inf)};
  std::vector<double> replicating = series.at("replicating").get<std::vector<double>>();
  std::sort(replicating.begin(), replicating.end());
  EXPECT_EQ(replicating, expected);
  // The replicas run: every one to the full steady rule; the first above f_high answers "below".
  const int replicas = work_all_with([&](const json& scene, json& result) {
    EXPECT_EQ(scene.at("stop").at("rule"), "steady") << scene.dump();
    if (scene.at("f").get<double>() == expected[2]) result["Q"] = 0.0;
    if (scene.at("f").get<double>() == expected[3]) result["status"] = "unstable";  // no answer
  });
  EXPECT_EQ(replicas, 4);
  EXPECT_EQ(m_server->search_pass(), 0);  // nothing more: the replicas were all it ran
  const json search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("replicas"), 2);
  const json& done = search.at("series").at(0);
  EXPECT_EQ(done.at("f_low"), f_low);  // the bracket is the search's own
  EXPECT_EQ(done.at("f_high"), f_high);
  EXPECT_TRUE(done.at("replicating").empty());
  const json& low = done.at("replicas").at("f_low");
  const json& high = done.at("replicas").at("f_high");
  EXPECT_EQ(low.at("f"), f_low);
  EXPECT_EQ(low.at("runs"), 3);
  EXPECT_EQ(low.at("flowing"), 0);
  EXPECT_EQ(high.at("runs"), 2);  // its own run and the one replica that answered
  EXPECT_EQ(high.at("flowing"), 1);
  EXPECT_EQ(high.at("fraction"), 0.5);
  EXPECT_LT(high.at("interval").at(0).get<double>(), 0.5);
  EXPECT_GT(high.at("interval").at(1).get<double>(), 0.5);
  EXPECT_EQ(done.at("replicas").at("agree"), false);
  // The logistic fit over every answered run, the replicas included: f_high answered both ways,
  // so f_50 sits at it, inside its 95 % interval; f_low's three arrests keep the interval above it.
  const json& fit = done.at("flowing_fit");
  ASSERT_EQ(fit.at("ok"), true) << fit.dump();
  EXPECT_EQ(fit.at("bounded"), true);
  EXPECT_EQ(fit.at("runs").get<int>(), done.at("jobs").get<int>() - 1);  // the unstable replica is left out
  EXPECT_GT(fit.at("flowing").get<int>(), 0);
  EXPECT_LT(fit.at("flowing").get<int>(), fit.at("runs").get<int>());
  const double f_50 = fit.at("f_50");
  EXPECT_NEAR(f_50 / f_high, 1.0, 1e-3) << fit.dump();
  EXPECT_GT(fit.at("interval").at(0).get<double>(), f_low);
  EXPECT_LT(fit.at("interval").at(0).get<double>(), f_high);
  EXPECT_GT(fit.at("interval").at(1).get<double>(), f_high);
  // The unstable replica is named, with its force to every digit, and undoes nothing.
  const std::string reason = done.at("reason");
  EXPECT_NE(reason.find("unstable"), std::string::npos) << reason;
  char exact[32];
  std::snprintf(exact, sizeof exact, "%.17g", expected[3]);
  EXPECT_NE(reason.find(exact), std::string::npos) << reason;
  // The f_c table and the collapse outside the search read the bracket, not the replicas.
  const json table = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("series").at(0);
  EXPECT_EQ(table.at("f_low"), f_low);
  EXPECT_EQ(table.at("f_high"), f_high);
  // The same search without replicas (another seed: the synthetic Q ignores it) ends on the
  // same bracket, with no replica job and replicas null.
  while (m_server->search_pass() > 0) work_all();
  const json plain_series = get_json("/v1/sweeps/" + std::to_string(plain) + "/fc").at("search").at("series").at(0);
  EXPECT_EQ(plain_series.at("f_low"), f_low);
  EXPECT_EQ(plain_series.at("f_high"), f_high);
  EXPECT_TRUE(plain_series.at("replicas").is_null());
  // One run per force, no force both ways: f_50 inside the bracket, the interval around it.
  const json& plain_fit = plain_series.at("flowing_fit");
  ASSERT_EQ(plain_fit.at("ok"), true) << plain_fit.dump();
  EXPECT_GT(plain_fit.at("f_50").get<double>(), f_low);
  EXPECT_LT(plain_fit.at("f_50").get<double>(), f_high);
  EXPECT_LT(plain_fit.at("interval").at(0).get<double>(), f_low);
  EXPECT_GT(plain_fit.at("interval").at(1).get<double>(), f_high);
  // Every forced job once (the synthetic runs are all steady-rule ones: nothing is superseded).
  std::set<double> forces;
  const json plain_jobs = get_json("/v1/sweeps/" + std::to_string(plain) + "/jobs");
  for (const auto& job : plain_jobs.at("jobs")) {
    if (job.at("f").get<double>() > 0.0) forces.insert(job.at("f").get<double>());
  }
  EXPECT_EQ(plain_fit.at("runs").get<std::size_t>(), forces.size());
  // An end at f_max takes its replicas downwards: a scene above f_max would be refused.
  // The synthetic Q reaches Q_th = 1e-4 H^2 at f = model_fc (1 + sqrt(1e-4/(alpha sqrt(dphi)))):
  // the cap just above that makes f_high = f_max.
  const double threshold_force = model_fc(0.86, 50) * (1.0 + std::sqrt(1e-4 / (k_alpha * std::sqrt(0.86 - k_phi_c))));
  const double f_max = threshold_force * 1.001;
  const auto capped = post_sweep({{"phi0", {0.86}},
                                  {"H", {50}},
                                  {"seeds", {3}},
                                  {"fc_search", {{"rel_tol", 0.03}, {"f_max", f_max}, {"replicas", 1}}}});
  work_all();  // its f = 0 job
  while (m_server->search_pass() > 0) work_all();
  const json capped_series = get_json("/v1/sweeps/" + std::to_string(capped) + "/fc").at("search").at("series").at(0);
  ASSERT_EQ(capped_series.at("state"), "converged") << capped_series.dump(2);
  ASSERT_EQ(capped_series.at("f_high").get<double>(), f_max);
  EXPECT_EQ(capped_series.at("replicas").at("f_high").at("runs"), 2);
  bool below_the_cap = false;
  const json capped_jobs = get_json("/v1/sweeps/" + std::to_string(capped) + "/jobs");
  for (const auto& job : capped_jobs.at("jobs")) {
    EXPECT_LE(job.at("f").get<double>(), f_max);
    below_the_cap = below_the_cap || job.at("f").get<double>() == std::nextafter(f_max, 0.0);
  }
  EXPECT_TRUE(below_the_cap);
  auto res =
      client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"replicas", 9}}}}).dump(),
                    "application/json");
  EXPECT_EQ(res->status, 400);
  const json refused = json::parse(res->body);
  EXPECT_EQ(refused.at("field"), "fc_search.replicas");
  EXPECT_NE(refused.at("error").get<std::string>().find("8"), std::string::npos) << refused.dump();
}

// prep_force_factor K: every forced job of a series prepares at K f_est (Eq:fc with the
// request's mu_s and the series' Pi), bit for bit, so the series is one family; its f = 0 job
// only relaxes (prep_time 0), since no forced job starts from its preparation. The bracket is the
// plain search's (the synthetic Q ignores the preparation). A preparation that turns out not to
// be well above f_c fails the series by name; a bad factor, or one beside defaults.prep_force,
// is refused and stores nothing.
TEST_F(ServerFixture, FcSearchPrepareAtAFactorOfTheEstimateAndFailWhenItIsNotLarge) {
  start();  // passes by hand
  const auto plain = post_sweep({{"phi0", {0.86}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.03}}}});
  const auto id = post_sweep(
      {{"phi0", {0.86}}, {"H", {50}}, {"seeds", {2}}, {"fc_search", {{"rel_tol", 0.03}, {"prep_force_factor", 4}}}});
  const double f_est = ja::continuum_fc(0.1, model_Pi(0.86), 0.86, 50);
  int pi_jobs = 0, forced_jobs = 0;
  for (int round = 0; round < 60 && m_server->search_pass() + work_all_with([&](const json&scene, json&) {
                                      if (scene.at("seed") != 2) return;
                                      if (scene.at("f").get<double>() == 0.0) {
                                        ++pi_jobs;
                                        EXPECT_EQ(scene.at("prep_time").get<double>(), 0.0) << scene.dump();
                                        return;
                                      }
                                      ++forced_jobs;
                                      EXPECT_EQ(scene.at("prep_force").get<double>(), 4 * f_est) << scene.dump();
                                      EXPECT_EQ(scene.at("prep_time").get<double>(), 10.0 * 50) << scene.dump();
                                    }) > 0;
       ++round) {
  }
  EXPECT_EQ(pi_jobs, 1);
  EXPECT_GE(forced_jobs, 4);
  const json search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("prep_force_factor"), 4.0);
  const json& series = search.at("series").at(0);
  EXPECT_EQ(series.at("prep_force").get<double>(), 4 * f_est);
  const json plain_series = get_json("/v1/sweeps/" + std::to_string(plain) + "/fc").at("search").at("series").at(0);
  EXPECT_TRUE(plain_series.at("prep_force").is_null());
  EXPECT_EQ(series.at("f_low"), plain_series.at("f_low"));
  EXPECT_EQ(series.at("f_high"), plain_series.at("f_high"));

  // mu_s 0.01 puts f_est ten times below the material's f_c (mu_s 0.1), so a preparation at
  // 2 f_est lies under f_c: the series climbs, and fails once f_low reaches prep_force/2.
  const auto low = post_sweep(
      {{"phi0", {0.86}}, {"H", {50}}, {"seeds", {3}}, {"fc_search", {{"mu_s", 0.01}, {"prep_force_factor", 2}}}});
  for (int round = 0; round < 60 && m_server->search_pass() + work_all() > 0; ++round) {
  }
  const json failed = get_json("/v1/sweeps/" + std::to_string(low) + "/fc").at("search");
  EXPECT_EQ(failed.at("state"), "failed") << failed.dump(2);
  const std::string reason = failed.at("series").at(0).at("reason");
  EXPECT_NE(reason.find("fc_search.prep_force_factor"), std::string::npos) << reason;
  EXPECT_GE(failed.at("series").at(0).at("f_low").get<double>() * 2,
            failed.at("series").at(0).at("prep_force").get<double>());
  EXPECT_LT(failed.at("series").at(0).at("f_low").get<double>(), model_fc(0.86, 50));
  EXPECT_EQ(m_server->search_pass(), 0);  // a failed series submits nothing more

  // A factor that puts prep_force past the scene's limit (10) fails the series by name at once,
  // instead of a scene refused on every pass: mu_s 5 at phi0 0.9, H 5 gives f_est 0.04.
  const auto over = post_sweep({{"phi0", {0.9}},
                                {"H", {5}},
                                {"seeds", {4}},
                                {"defaults", {{"L", 10}}},
                                {"fc_search", {{"mu_s", 5}, {"prep_force_factor", 1000}}}});
  for (int round = 0; round < 5 && m_server->search_pass() + work_all() > 0; ++round) {
  }
  const json over_search = get_json("/v1/sweeps/" + std::to_string(over) + "/fc").at("search");
  EXPECT_EQ(over_search.at("state"), "failed") << over_search.dump(2);
  EXPECT_EQ(over_search.at("jobs_used"), 1);  // the f = 0 job alone
  const std::string over_reason = over_search.at("series").at(0).at("reason");
  EXPECT_NE(over_reason.find("exceeds the scene's limit 10"), std::string::npos) << over_reason;
  EXPECT_NE(over_reason.find("fc_search.prep_force_factor must be at most"), std::string::npos) << over_reason;

  const auto before = footprint();
  for (const json& fc_search :
       {json{{"prep_force_factor", 1.5}}, json{{"prep_force_factor", "4"}}, json{{"prep_force_factor", 1e4}}}) {
    auto res = client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", fc_search}}).dump(),
                             "application/json");
    ASSERT_EQ(res->status, 400) << fc_search.dump();
    const json refused = json::parse(res->body);
    EXPECT_EQ(refused.at("field"), "fc_search.prep_force_factor");
    if (fc_search.at("prep_force_factor").is_number()) {
      EXPECT_NE(refused.at("error").get<std::string>().find("[2, 1000]"), std::string::npos) << refused.dump();
    }
  }
  auto both = client().Post("/v1/sweeps",
                            json({{"phi0", {0.85}},
                                  {"H", {100}},
                                  {"defaults", {{"prep_force", 1e-4}}},
                                  {"fc_search", {{"prep_force_factor", 4}}}})
                                .dump(),
                            "application/json");
  ASSERT_EQ(both->status, 400);
  EXPECT_EQ(json::parse(both->body).at("field"), "fc_search.prep_force_factor");
  // The forced jobs' defaults are checked at submit, though the f = 0 job overrides prep_time
  // (and stop): a bad one is refused by name, not on every pass later; prep_time 0 would leave
  // the factor nothing to set.
  for (const json& defaults : {json{{"prep_time", -5}}, json{{"prep_time", 0}}}) {
    auto res = client().Post(
        "/v1/sweeps",
        json({{"phi0", {0.85}}, {"H", {100}}, {"defaults", defaults}, {"fc_search", {{"prep_force_factor", 4}}}})
            .dump(),
        "application/json");
    ASSERT_EQ(res->status, 400) << defaults.dump();
    EXPECT_EQ(json::parse(res->body).at("field"), "defaults.prep_time") << res->body;
  }
  auto bad_stop = client().Post("/v1/sweeps",
                                json({{"phi0", {0.85}},
                                      {"H", {100}},
                                      {"defaults", {{"stop", {{"rule", "steady"}, {"rel_tol", 5}}}}},
                                      {"fc_search", json::object()}})
                                    .dump(),
                                "application/json");
  ASSERT_EQ(bad_stop->status, 400) << bad_stop->body;
  EXPECT_NE(json::parse(bad_stop->body).at("field").get<std::string>().find("defaults.stop"), std::string::npos)
      << bad_stop->body;
  EXPECT_EQ(footprint(), before);
}

// The search reads only Pi(phi0) from its f = 0 job: the FIRE-relaxed pressure of the family's
// preparation. By default (pi_job relaxation) that job stops after 1 time unit of production; it
// is still flowing from the preparation then, so /pressure leaves it out while the search takes
// its Pi. pi_job static_run keeps the f = 0 run to arrest; anything else is refused by name.
TEST_F(ServerFixture, FcSearchPiJobStopsAfterThePreparationAndStaysOutOfThePressureFit) {
  start();
  auto f0_scene = [&](std::int64_t sweep_id) {
    const auto jobs = store().sweep_jobs(sweep_id);
    EXPECT_EQ(jobs.size(), 1u);
    const json scene = json::parse(jobs.at(0).scene_json);
    EXPECT_EQ(scene.at("f"), 0.0);
    return scene;
  };
  const auto relaxation = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", json::object()}});
  const json quick = f0_scene(relaxation);
  EXPECT_EQ(quick.at("stop"), json({{"rule", "fixed"}, {"time", jamflow::sweep::k_pi_job_production_time}}));
  const auto static_run = post_sweep({{"phi0", {0.86}}, {"H", {100}}, {"fc_search", {{"pi_job", "static_run"}}}});
  EXPECT_EQ(f0_scene(static_run).at("stop").at("rule"), "steady");

  // The relaxation job's result: still flowing at f = 0 (Q above Q_th), the family's Pi relaxed.
  const auto worker = store().register_worker("test", ::getpid());
  const double Pi = model_Pi(0.85);
  while (auto lease = store().claim(worker, 60.0)) {
    const json scene = json::parse(lease->scene_json);
    json result = synthetic_result(scene);
    if (scene.at("phi0") == 0.85) {
      result["status"] = "flowing";
      result["stop_reason"] = "fixed_time";
      result["production_time"] = jamflow::sweep::k_pi_job_production_time;
      result["Q"] = 40.0 * ja::flux_threshold(100.0);
      result["plate_pressure"] = 3.0 * Pi;  // the preparation flow's pressure, not Pi
    }
    store().complete(lease->job_id, lease->token, result.dump());
  }
  // Its dynamic plate pressure enters no fit (source arrested); its FIRE-relaxed Pi is the static
  // pressure of the family, which the default source reads.
  const json arrested = get_json("/v1/sweeps/" + std::to_string(relaxation) + "/pressure?source=arrested");
  EXPECT_TRUE(arrested.at("series").empty()) << arrested.dump();
  EXPECT_TRUE(arrested.at("moving").empty()) << arrested.dump();  // it stopped at the switch: not a moving run
  const json relaxed = get_json("/v1/sweeps/" + std::to_string(relaxation) + "/pressure");
  ASSERT_EQ(relaxed.at("series").size(), 1u) << relaxed.dump();
  EXPECT_EQ(relaxed.at("series").at(0).at("points").at(0).at("P").get<double>(), Pi);
  EXPECT_TRUE(relaxed.at("series").at(0).at("points").at(0).at("P_arrested").is_null());
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(static_run) + "/pressure").at("series").size(), 1u);
  const json search = get_json("/v1/sweeps/" + std::to_string(relaxation) + "/fc").at("search");
  EXPECT_EQ(search.at("pi_job"), "relaxation");
  EXPECT_NEAR(search.at("series").at(0).at("Pi").get<double>(), Pi, 1e-15);
  EXPECT_EQ(search.at("series").at(0).at("state"), "run");  // its first bracket comes from that Pi
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(static_run) + "/fc").at("search").at("pi_job"), "static_run");

  auto res =
      client().Post("/v1/sweeps", json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"pi_job", "fast"}}}}).dump(),
                    "application/json");
  EXPECT_EQ(res->status, 400);
  const json error = json::parse(res->body);
  EXPECT_EQ(error.at("field"), "fc_search.pi_job");
  EXPECT_NE(error.at("error").get<std::string>().find("\"relaxation\" or \"static_run\""), std::string::npos)
      << error.dump();
}
