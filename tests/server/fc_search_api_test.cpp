// jamflow-server integration tests of the fc_search: the f50 design on the synthetic material,
// on synthetic bands of fresh seeds and on a real small scene, the driver's rounds, the options
// it takes and the ones it refuses by name, and a stored search of the removed bisection method.
#include <sqlite3.h>

#include <fstream>
#include <sstream>

#include "server_fixture.hpp"

using namespace jamflow::test;  // NOLINT(google-build-using-namespace): the fixture's names

namespace {

// Every series of the search's /fc once it stops running (the driver thread polls; the jobs are
// completed by `work` each turn), or the last answer at the deadline.
json search_until_done(const std::function<void()>& work, const std::function<json()>& answer,
                       std::chrono::seconds limit) {
  json search;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    work();
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    search = answer().at("search");
    if (search.at("state") != "running") break;
  }
  return search;
}

}  // namespace

// The synthetic material has a sharp threshold (no seed changes a side): f_50 is where model_Q
// crosses Q_th, and every series' interval must hold it.
TEST_F(ServerFixture, FcSearchConvergesOnSyntheticModel) {
  start(std::nullopt, 10000, std::chrono::milliseconds(20));
  const json request = {{"name", "search"},
                        {"phi0", {0.85, 0.86}},
                        {"H", {100, 200}},
                        {"fc_search", {{"ci", 0.15}, {"mu_s", 0.15}}},
                        {"defaults", {{"L", 20}}}};
  auto res = client().Post("/v1/sweeps", request.dump(), "application/json");
  ASSERT_EQ(res->status, 201) << res->body;
  const auto body = json::parse(res->body);
  EXPECT_EQ(body.at("kind"), "fc_search");
  EXPECT_EQ(body.at("jobs"), 4);  // the f = 0 pressure jobs
  const std::string id = std::to_string(body.at("id").get<std::int64_t>());
  const json search = search_until_done([&] { work_all(); }, [&] { return get_json("/v1/sweeps/" + id + "/fc"); },
                                        std::chrono::seconds(60));
  ASSERT_EQ(search.at("state"), "converged") << search.dump(2);
  EXPECT_EQ(search.at("method"), "f50");
  EXPECT_FALSE(search.at("bisection_record").get<bool>());
  ASSERT_EQ(search.at("series").size(), 4u);
  for (const auto& s : search.at("series")) {
    const double phi0 = s.at("phi0"), H = s.at("H");
    EXPECT_LE(s.at("half_width").get<double>(), 0.15);
    EXPECT_LE(model_Q(phi0, H, s.at("ci_low").get<double>()), ja::flux_threshold(H)) << s.dump();
    EXPECT_GT(model_Q(phi0, H, s.at("ci_high").get<double>()), ja::flux_threshold(H)) << s.dump();
    EXPECT_NEAR(s.at("Pi").get<double>(), model_Pi(phi0), 1e-12);
    EXPECT_EQ(s.at("runs"), s.at("seeds"));  // every run on a fresh seed
  }
  EXPECT_GT(search.at("particle_steps_used").get<std::int64_t>(), 0);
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
  // The plain fc table of the same runs: a sharp threshold brackets every series.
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
                        {"fc_search", {{"ci", 0.3}, {"max_jobs", 24}}},
                        {"defaults", {{"L", 10}, {"prep_time", 50}, {"max_time", 300}}}};
  const auto id = std::to_string(post_sweep(request));
  const json search = search_until_done([&] { simulate_all(); }, [&] { return get_json("/v1/sweeps/" + id + "/fc"); },
                                        std::chrono::seconds(50));
  ASSERT_NE(search.at("state"), "running") << search.dump(2);
  ASSERT_NE(search.at("state"), "failed") << search.dump(2);
  const auto& s = search.at("series").at(0);
  std::cout << "real-scene search: " << s.dump() << std::endl;
  EXPECT_GT(s.at("Pi").get<double>(), 0.0);
  const double f_c = s.at("f_c");
  EXPECT_LT(s.at("ci_low").get<double>(), f_c);
  EXPECT_GT(s.at("ci_high").get<double>(), f_c);
  EXPECT_GT(f_c, 3e-5);
  EXPECT_LT(f_c, 3e-3);
  // particle_steps_used counts each family's preparation once: a run's family is its seed's
  // (the f = 0 job shares the pool's first seed with the first forced run), and every result
  // counts the preparation it started from (preparation_particle_steps: the steps before the
  // switch, N (steps - production steps)).
  std::int64_t after_switch = 0, summed = 0;
  std::map<std::uint64_t, std::int64_t> preparation_of_seed;
  const json listing = get_json("/v1/sweeps/" + id + "/jobs");  // by name: the loop walks it
  for (const auto& row : listing.at("jobs")) {
    const json job = get_json("/v1/jobs/" + std::to_string(row.at("job_id").get<std::int64_t>()));
    const json& result = job.at("result");
    const std::int64_t steps = result.at("particle_steps"), prep = result.at("preparation_particle_steps");
    const double production_steps = result.at("production_time").get<double>() / 0.05;
    EXPECT_NEAR(static_cast<double>(steps - prep), result.at("N").get<double>() * production_steps, 1.0);
    const auto seed = row.at("seed").get<std::uint64_t>();
    const auto [it, fresh] = preparation_of_seed.try_emplace(seed, prep);
    if (!fresh) EXPECT_EQ(it->second, prep);  // one seed, one preparation
    after_switch += steps - prep;
    summed += steps;
  }
  std::int64_t preparations = 0;
  for (const auto& [seed, prep] : preparation_of_seed) preparations += prep;
  EXPECT_GT(preparation_of_seed.size(), 2u);
  EXPECT_EQ(search.at("particle_steps_used").get<std::int64_t>(), after_switch + preparations);
  EXPECT_LT(search.at("particle_steps_used").get<std::int64_t>(), summed);  // seed 1's preparation once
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
  const json& search = fc.at("search");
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
    json s = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("series").at(0);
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

// The six options, each refused by name out of range; every option the bisection took, and
// f_min and f_max, refused by name with what to use instead; nothing stored for a refusal.
TEST_F(ServerFixture, FcSearchRefusesRemovedOptionsByNameWithWhatToUseInstead) {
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
  r["fc_search"] = {{"max_jobs", 1}};
  refused(r, "fc_search.max_jobs", "[2, 1000]");
  r["fc_search"] = {{"mu_s", 0}};
  refused(r, "fc_search.mu_s", "(0, 10]");
  r["fc_search"] = {{"classify", 1}};
  refused(r, "fc_search.classify", "true or false");
  r["fc_search"] = {{"pi_job", "fast"}};
  refused(r, "fc_search.pi_job", "\"relaxation\" or \"static_run\"");
  r["fc_search"] = {{"method", "bisection"}};
  refused(r, "fc_search.method", "\"bisection\" was removed");
  r["fc_search"] = {{"method", "newton"}};
  refused(r, "fc_search.method", "must be \"f50\"");
  const std::vector<std::pair<std::string, std::string>> removed = {{"rel_tol", "fc_search.ci"},
                                                                    {"bracket_factor", "fc_search.mu_s"},
                                                                    {"confirm_f_c", "fc_search.classify"},
                                                                    {"extend_unsettled", "defaults.max_time"},
                                                                    {"forces_per_round", "free workers"},
                                                                    {"onset", "steady Q"},
                                                                    {"placement", "shrink"},
                                                                    {"replicas", "fresh seed"},
                                                                    {"prep_force_factor", "defaults.prep_force"}};
  for (const auto& [key, instead] : removed) {
    r["fc_search"] = {{key, 1}};
    refused(r, "fc_search." + key, "removed with the bisection method");
    refused(r, "fc_search." + key, instead);
  }
  for (const char* key : {"f_min", "f_max"}) {
    r["fc_search"] = {{key, 1e-5}};
    refused(r, std::string("fc_search.") + key, "was removed on 2026-12-25");
  }
  r["fc_search"] = {{"budget", 3}};
  refused(r, "fc_search.budget", "allowed: ci, classify, max_jobs, method, mu_s, pi_job");
  r["fc_search"] = json::object();
  r["seeds"] = {7};
  refused(r, "seeds", "at least 2 seeds");
  r["seeds"] = {7, 7};
  refused(r, "seeds", "distinct");
  EXPECT_EQ(footprint(), before);
  // A pool of the user's seeds: the f = 0 job runs on its first; method "f50" is the default.
  r["seeds"] = {1001, 1002, 1003};
  r["fc_search"] = {{"method", "f50"}};
  const auto id = post_sweep(r);
  const auto jobs = store().sweep_jobs(id);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(json::parse(jobs.at(0).scene_json).at("seed"), 1001);
}

TEST_F(ServerFixture, FcSearchStopsWhenCancelledAndFailsBelowJamming) {
  start();  // no driver thread: passes by hand
  const json request = {{"phi0", {0.83, 0.85}}, {"H", {100}}, {"fc_search", json::object()}};
  const auto id = post_sweep(request);
  EXPECT_EQ(m_server->search_pass(), 0);  // the f = 0 jobs are pending
  work_all();
  // phi0 = 0.85 only, one run: no worker is free, and a series with nothing in flight gets one.
  EXPECT_EQ(m_server->search_pass(), 1);
  auto search = get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search");
  EXPECT_EQ(search.at("state"), "running");
  for (const auto& s : search.at("series")) {
    if (s.at("phi0") == 0.83) {
      EXPECT_EQ(s.at("state"), "failed");
      EXPECT_NE(s.at("reason").get<std::string>().find("below jamming"), std::string::npos);
    }
  }
  auto res = client().Delete("/v1/sweeps/" + std::to_string(id));
  ASSERT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body).at("cancelled"), 1);  // the child's queued run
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
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"ci", 0.05}}}});
  work_all();                                     // the f = 0 job (one worker registered)
  store().register_worker("second", ::getpid());  // two workers alive, both free
  EXPECT_EQ(m_server->search_pass(), 2);          // one run per free worker
  EXPECT_EQ(m_server->search_pass(), 0);          // both busy (queued): nothing more
  work_all();
  EXPECT_EQ(m_server->search_pass(), 2);
  const auto forced = child_scenes(id);
  ASSERT_EQ(forced.size(), 4u);
  std::set<std::uint64_t> seeds;
  for (const auto& scene : forced) {
    EXPECT_EQ(scene.at("stop").at("rule"), "classify");
    seeds.insert(scene.at("seed").get<std::uint64_t>());
  }
  EXPECT_EQ(seeds.size(), forced.size());  // every run a fresh seed
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(id) + "/fc").at("search").at("classify"), true);
  // classify false: the full steady rule.
  const auto full = post_sweep({{"phi0", {0.86}}, {"H", {100}}, {"fc_search", {{"classify", false}}}});
  work_all();
  m_server->search_pass();
  const auto full_forced = child_scenes(full);
  ASSERT_FALSE(full_forced.empty());
  for (const auto& scene : full_forced) EXPECT_EQ(scene.at("stop").at("rule"), "steady");
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(full) + "/fc").at("search").at("classify"), false);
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
    json scene = json::parse(jobs.at(0).scene_json);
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
  EXPECT_EQ(search.at("series").at(0).at("state"), "run");  // its first round is centred on that Pi's estimate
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

namespace {

// A store of the jamflow that still had the bisection (commit 6a782b5): one converged bisection
// search (0.87, H 10, L 10, seed 1, rel_tol 0.1, one replica per end), made by
// tests/search/fixtures/make_bisection_store.sh and loaded here into `path`.
void load_bisection_store(const std::string& path) {
  std::ifstream in(std::string(JAMFLOW_SOURCE_DIR) + "/tests/search/fixtures/store_bisection.sql");
  ASSERT_TRUE(in) << "tests/search/fixtures/store_bisection.sql";
  std::stringstream sql;
  sql << in.rdbuf();
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  const int rc = sqlite3_exec(db, sql.str().c_str(), nullptr, nullptr, &error);
  const std::string message = error ? error : "";
  sqlite3_free(error);
  sqlite3_close(db);
  ASSERT_EQ(rc, SQLITE_OK) << message;
}

}  // namespace

// An old store's bisection search is not lost: /fc answers it from its runs through the f50
// estimator (one seed: its runs count as one sample, so the interval is as wide as one seed's
// bracket allows), and the driver never gives it a new run.
TEST_F(ServerFixture, FcSearchAStoredBisectionSearchAnswersThroughTheF50Estimator) {
  const auto dir = std::filesystem::temp_directory_path() / ("jamflow_bisection_store_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "jobs.sqlite").string();
  load_bisection_store(db);
  if (HasFatalFailure()) return;
  m_instance = std::make_unique<jamflow::test::InProcessServer>("jamflow_server_test", [&](jh::ServerOptions& options) {
    options.db_path = db;
    options.data_dir = (dir / "data").string();
  });
  m_server = &m_instance->server();
  const auto before = footprint();
  const json fc = get_json("/v1/sweeps/1/fc");
  const json& search = fc.at("search");
  EXPECT_EQ(search.at("method"), "f50");
  EXPECT_TRUE(search.at("bisection_record").get<bool>());
  EXPECT_EQ(search.at("state"), "stopped");
  EXPECT_TRUE(search.at("ci").is_null());
  EXPECT_EQ(search.at("seed_pool").at("size"), 1);
  const json& s = search.at("series").at(0);
  EXPECT_EQ(s.at("state"), "stopped");
  EXPECT_NE(s.at("reason").get<std::string>().find("bisection"), std::string::npos) << s.at("reason");
  // Every forced run listed, each on seed 1; the classified run its confirmation superseded once.
  std::set<std::uint64_t> seeds;
  int answered = 0;
  for (const auto& run : s.at("samples")) {
    seeds.insert(run.at("seed").get<std::uint64_t>());
    answered += !run.at("side").is_null();
  }
  EXPECT_EQ(seeds, std::set<std::uint64_t>{1});
  EXPECT_EQ(s.at("runs"), answered);
  EXPECT_EQ(s.at("seeds"), 1);
  EXPECT_GE(answered, 5);
  ASSERT_FALSE(s.at("f_c").is_null()) << s.dump();
  EXPECT_LT(s.at("ci_low").get<double>(), s.at("f_c").get<double>());
  EXPECT_GT(s.at("ci_high").get<double>(), s.at("f_c").get<double>());
  // One seed is one sample: the interval is wider than the bracket the bisection converged on.
  const json& grid = fc.at("series").at(0);
  ASSERT_EQ(grid.at("state"), "bracketed") << grid.dump();
  EXPECT_LT(s.at("ci_low").get<double>(), grid.at("f_low").get<double>());
  EXPECT_GT(s.at("ci_high").get<double>(), grid.at("f_high").get<double>());
  // The driver does not advance it, even with a worker free.
  store().register_worker("test", ::getpid());
  EXPECT_EQ(m_server->search_pass(), 0);
  EXPECT_EQ(footprint(), before);
  EXPECT_EQ(get_json("/v1/sweeps/1").at("kind"), "fc_search");
  m_instance.reset();
  std::filesystem::remove_all(dir);
}
