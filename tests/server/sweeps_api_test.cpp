// jamflow-server integration tests of the sweeps, jobs, health and error surfaces: submissions,
// dedupe, every error class, auth, cancellation, concurrency, and the process's own shutdown.
#include "server_fixture.hpp"

using namespace jamflow::test;  // NOLINT(google-build-using-namespace): the fixture's names

namespace {

void expect_matches_jobs_schema(const json& body) {
  std::ifstream in(std::string(JAMFLOW_SOURCE_DIR) + "/schema/responses.schema.json");
  const json schema = json::parse(in);
  const json& def = schema.at("$defs").at("sweep_jobs");
  for (const auto& key : def.at("required")) EXPECT_TRUE(body.contains(key.get<std::string>())) << key;
  const json& item = def.at("properties").at("jobs").at("items");
  std::set<std::string> required, properties;
  for (const auto& key : item.at("required")) required.insert(key.get<std::string>());
  for (const auto& [key, value] : item.at("properties").items()) properties.insert(key);
  EXPECT_EQ(required, properties);
  const std::set<std::string> states = {"queued", "running", "done", "failed", "cancelled"};
  for (const auto& job : body.at("jobs")) {
    std::set<std::string> keys;
    for (const auto& [key, value] : job.items()) keys.insert(key);
    EXPECT_EQ(keys, properties) << job.dump();
    EXPECT_TRUE(job.at("job_id").is_number_integer());
    EXPECT_TRUE(states.count(job.at("state").get<std::string>())) << job.dump();
  }
}

std::vector<std::int64_t> ids_in_state(const json& jobs, const std::string& state) {
  std::vector<std::int64_t> out;
  for (const auto& job : jobs) {
    if (job.at("state") == state) out.push_back(job.at("job_id").get<std::int64_t>());
  }
  return out;
}

}  // namespace

TEST(ConstantTime, Equality) {
  EXPECT_TRUE(jamflow::http::constant_time_equal("secret", "secret"));
  EXPECT_FALSE(jamflow::http::constant_time_equal("secret", "secreT"));
  EXPECT_FALSE(jamflow::http::constant_time_equal("secret", "secret2"));
  EXPECT_FALSE(jamflow::http::constant_time_equal("", "x"));
}

TEST_F(ServerFixture, HealthAndMetrics) {
  start();
  const auto health = get_json("/healthz");
  EXPECT_EQ(health.at("status"), "ok");
  EXPECT_GE(health.at("schema_version").get<int>(), 1);
  post_sweep(grid_request());
  auto res = client().Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_NE(res->get_header_value("Content-Type").find("text/plain"), std::string::npos);
  EXPECT_NE(res->body.find("jamflow_jobs{state=\"queued\"} 12\n"), std::string::npos) << res->body;
  EXPECT_NE(res->body.find("jamflow_sweeps 1\n"), std::string::npos);
  EXPECT_NE(res->body.find("jamflow_workers_alive "), std::string::npos);
  EXPECT_NE(res->body.find("jamflow_particle_steps_per_second "), std::string::npos);
}

TEST_F(ServerFixture, SubmitGridDedupesAndReportsProgress) {
  start();
  auto res = client().Post("/v1/sweeps", grid_request().dump(), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 201);
  auto body = json::parse(res->body);
  EXPECT_EQ(body.at("jobs"), 12);
  EXPECT_EQ(body.at("reused"), 0);
  EXPECT_EQ(body.at("kind"), "grid");
  const std::int64_t id = body.at("id");

  // The same scenes again: every job reused, none created.
  res = client().Post("/v1/sweeps", grid_request().dump(), "application/json");
  body = json::parse(res->body);
  EXPECT_EQ(body.at("jobs"), 12);
  EXPECT_EQ(body.at("reused"), 12);
  EXPECT_EQ(store().metrics().jobs.total(), 12);

  auto sweep = get_json("/v1/sweeps/" + std::to_string(id));
  EXPECT_EQ(sweep.at("counts").at("queued"), 12);
  EXPECT_EQ(sweep.at("progress"), 0.0);
  EXPECT_TRUE(sweep.at("eta_s").is_null());
  EXPECT_EQ(sweep.at("request").at("name"), "grid");
  work_all();
  sweep = get_json("/v1/sweeps/" + std::to_string(id));
  EXPECT_EQ(sweep.at("counts").at("done"), 12);
  EXPECT_EQ(sweep.at("progress"), 1.0);
  EXPECT_EQ(sweep.at("particle_steps_done"), 12000);
  EXPECT_EQ(sweep.at("particle_steps_remaining_estimate"), 0.0);

  const auto list = get_json("/v1/sweeps");
  ASSERT_EQ(list.at("sweeps").size(), 2u);
  EXPECT_GT(list.at("sweeps")[0].at("id").get<int>(), list.at("sweeps")[1].at("id").get<int>());  // newest first
}

TEST_F(ServerFixture, FRangeExpands) {
  start();
  json log_request = {{"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 1e-6}, {"max", 1e-4}, {"count", 3}}}};
  const auto id = post_sweep(log_request);
  const auto jobs = store().sweep_jobs(id);
  ASSERT_EQ(jobs.size(), 3u);
  std::set<double> forces;
  for (const auto& job : jobs) forces.insert(json::parse(job.scene_json).at("f").get<double>());
  ASSERT_EQ(forces.size(), 3u);
  EXPECT_EQ(*forces.begin(), 1e-6);  // the ends exactly, the middle to rounding
  EXPECT_NEAR(*std::next(forces.begin()), 1e-5, 1e-18);
  EXPECT_EQ(*forces.rbegin(), 1e-4);
  json lin_request = {
      {"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 0.0}, {"max", 2e-4}, {"count", 3}, {"spacing", "lin"}}}};
  const auto lin = post_sweep(lin_request);
  forces.clear();
  for (const auto& job : store().sweep_jobs(lin)) forces.insert(json::parse(job.scene_json).at("f").get<double>());
  EXPECT_EQ(forces, (std::set<double>{0.0, 1e-4, 2e-4}));
}

TEST_F(ServerFixture, BadRequestsAre400WithFieldAndChangeNothing) {
  start(std::nullopt, 50);
  post_sweep(grid_request());
  const auto before = footprint();
  struct Case {
    std::string body;
    json field;
  };
  auto with = [](const char* key, json value) {
    json r = grid_request();
    r[key] = std::move(value);
    return r.dump();
  };
  json both = grid_request();
  both["f_range"] = {{"min", 1e-6}, {"max", 1e-5}, {"count", 2}};
  json no_force = grid_request();
  no_force.erase("f");
  const std::vector<Case> cases{
      {"{\"phi0\": [0.85", nullptr},
      {"{\"phi0\": [1e400], \"H\": [100], \"f\": [0]}", nullptr},
      {"{\"name\": \"\xff\xfe\", \"phi0\": [0.85], \"H\": [100], \"f\": [0]}", nullptr},
      {"[1, 2]", ""},
      {std::string(100, '[') + std::string(100, ']'), nullptr},
      {with("phi0", {0.85, 1.2}), "phi0[1]"},
      {with("phi0", {0.0}), "phi0[0]"},
      {with("phi0", "0.85"), "phi0"},
      {with("phi0", json::array()), "phi0"},
      {with("H", {100, 4}), "H[1]"},
      {with("f", {1e-5, -1e-6}), "f[1]"},
      {with("f", {"x"}), "f[0]"},
      {with("f", {0.0, {{"min", 1e-6}, {"count", 3}}}), "f[1].max"},
      {with("f", {0.0, {{"min", 0.0}, {"max", 1e-5}, {"count", 3}}}), "f[1].min"},
      {with("f", {{{"min", 1e-6}, {"max", 1e-5}, {"count", 3}, {"steps", 2}}}), "f[0].steps"},
      {with("f", {{{"min", 1e-6}, {"max", 20.0}, {"count", 3}}}), "f[0]"},
      {with("phi0", {{{"min", 0.8}, {"max", 1.2}, {"count", 3}, {"spacing", "lin"}}}), "phi0[0]"},
      {with("defaults", {{"dt", 0.5}}), "defaults.dt"},
      {with("defaults", {{"dt", 0.0}}), "defaults.dt"},
      {with("defaults", {{"phi0", 0.8}}), "defaults.phi0"},
      {with("defaults", {{"seed", 3}}), "defaults.seed"},
      {with("defaults", {{"colour", "red"}}), "defaults.colour"},
      // 43,014 disks needing a 3 GB cell grid: past the scene memory limit.
      {json({{"phi0", {1e-4}}, {"H", {5000}}, {"f", {1e-3}}, {"defaults", {{"L", 100000}}}}).dump(), "defaults.L"},
      {with("defaults", {{"accuracy", "sloppy"}}), "defaults.accuracy"},
      {with("defaults", {{"stop", {{"rule", "never"}}}}), "defaults.stop.rule"},
      {with("bogus", 1), "bogus"},
      {with("priority", 5000), "priority"},
      {with("priority", 1.5), "priority"},
      {with("seeds", {-1}), "seeds[0]"},
      {with("name", ""), "name"},
      {with("f_range", {{"min", 0.0}, {"max", 1e-5}, {"count", 3}}), "f"},
      {both.dump(), "f"},
      {no_force.dump(), "f"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 0.0}, {"max", 1e-5}, {"count", 3}}}}).dump(),
       "f_range.min"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 1e-5}, {"max", 1e-6}, {"count", 3}}}}).dump(),
       "f_range.max"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 1e-6}, {"max", 1e-5}, {"count", 0}}}}).dump(),
       "f_range.count"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"rel_tol", 0.05}}}}).dump(), "fc_search.rel_tol"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", {{"speed", 1}}}}).dump(), "fc_search.speed"},
      {json({{"phi0", {0.85}}, {"H", {100}}, {"fc_search", json::object()}, {"seeds", {1}}}).dump(), "seeds"},
      // Too many jobs: 51 > the configured 50.
      {json({{"phi0", {0.85}}, {"H", {100}}, {"f_range", {{"min", 1e-6}, {"max", 1e-5}, {"count", 51}}}}).dump(),
       nullptr},
  };
  for (const auto& c : cases) {
    auto res = client().Post("/v1/sweeps", c.body, "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << c.body << " -> " << res->body;
    const auto doc = json::parse(res->body);
    ASSERT_TRUE(doc.contains("error") && doc.contains("field")) << res->body;
    EXPECT_EQ(doc.at("field"), c.field) << c.body << " -> " << res->body;
    const std::string message = doc.at("error");
    ASSERT_FALSE(message.empty());
    // Lower-case, unless it starts with a field's own name (H, L).
    EXPECT_TRUE(std::islower(static_cast<unsigned char>(message[0])) || message.rfind("H ", 0) == 0) << message;
  }
  // The range is named in the message.
  auto res = client().Post("/v1/sweeps", with("phi0", {1.2}), "application/json");
  EXPECT_NE(json::parse(res->body).at("error").get<std::string>().find("(0, 0.95]"), std::string::npos);
  EXPECT_EQ(footprint(), before);
}

TEST_F(ServerFixture, BodiesOverOneMebibyteAre413ChunkedOrNot) {
  start();
  const auto before = footprint();
  // A valid-looking JSON document padded past the cap.
  const std::string big =
      "{\"name\": \"" + std::string((1 << 20) + 10, 'x') + "\", \"phi0\": [0.85], \"H\": [100], \"f\": [0]}";
  auto res = client().Post("/v1/sweeps", big, "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 413);
  EXPECT_EQ(json::parse(res->body).at("field"), nullptr);

  std::size_t sent = 0;
  res = client().Post(
      "/v1/sweeps",
      [&](std::size_t, httplib::DataSink& sink) {
        const std::string chunk(std::size_t{64} * 1024, ' ');
        if (sent < std::size_t{3} << 20) {
          sent += chunk.size();
          return sink.write(chunk.data(), chunk.size());
        }
        sink.done();
        return true;
      },
      "application/json");
  ASSERT_TRUE(res) << "no response to the chunked body";
  EXPECT_EQ(res->status, 413) << res->body;
  EXPECT_EQ(footprint(), before);

  // Just under the cap is read (and then judged on its content).
  const std::string padded = "{\"phi0\": [0.85], \"H\": [100], \"f\": [0]}" + std::string((1 << 20) - 100, ' ');
  res = client().Post("/v1/sweeps", padded, "application/json");
  EXPECT_EQ(res->status, 201) << res->body;
}

TEST_F(ServerFixture, UnknownIdsAre404AndWrongMethodsAre405) {
  start();
  for (const char* path : {"/v1/sweeps/999", "/v1/sweeps/999/flux", "/v1/sweeps/999/fc", "/v1/sweeps/999/pressure",
                           "/v1/sweeps/999/collapse", "/v1/jobs/999", "/v1/sweeps/abc", "/v1/jobs/-1"}) {
    const auto doc = get_json(path, 404);
    EXPECT_EQ(doc.at("field"), "id") << path;
  }
  EXPECT_EQ(get_json("/v1/nothing", 404).at("field"), nullptr);
  EXPECT_EQ(get_json("/v1/%FF%FE", 404).at("field"), nullptr);  // not UTF-8: still a JSON body
  auto res = client().Delete("/v1/sweeps/999");
  EXPECT_EQ(res->status, 404);

  res = client().Put("/v1/sweeps", "{}", "application/json");
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "GET, POST");
  EXPECT_TRUE(json::parse(res->body).contains("error"));
  res = client().Post("/v1/sweeps/1/flux", "{}", "application/json");
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "GET");
  res = client().Delete("/healthz");
  EXPECT_EQ(res->status, 405);
  res = client().Post("/v1/jobs/1", "{}", "application/json");
  EXPECT_EQ(res->status, 405);
  // Every registered route is in the one table: a lease route answers 405 with its own methods,
  // a path no handler serves is a 404 even below /v1/leases.
  res = client().Get("/v1/leases/claim");
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "POST");
  res = client().Get("/v1/leases/7/checkpoint/extra");
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(footprint(), (std::pair<std::size_t, std::int64_t>{0, 0}));
}

TEST_F(ServerFixture, TokenGuardsMutatingRequests) {
  start(std::string("s3cret-token"));
  auto c = client();
  auto res = c.Post("/v1/sweeps", grid_request().dump(), "application/json");
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(json::parse(res->body).at("field"), "Authorization");
  res = c.Post("/v1/sweeps", {{"Authorization", "Bearer wrong"}}, grid_request().dump(), "application/json");
  EXPECT_EQ(res->status, 401);
  res = c.Post("/v1/sweeps", {{"Authorization", "Bearer s3cret-token2"}}, grid_request().dump(), "application/json");
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(footprint(), (std::pair<std::size_t, std::int64_t>{0, 0}));
  res = c.Post("/v1/sweeps", {{"Authorization", "Bearer s3cret-token"}}, grid_request().dump(), "application/json");
  ASSERT_EQ(res->status, 201) << res->body;
  const auto id = json::parse(res->body).at("id").get<std::int64_t>();
  EXPECT_EQ(get_json("/v1/sweeps/" + std::to_string(id)).at("id"), id);  // reads need no token
  res = c.Delete("/v1/sweeps/" + std::to_string(id));
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(store().metrics().jobs.queued, 12);
  res = c.Delete("/v1/sweeps/" + std::to_string(id), {{"Authorization", "Bearer s3cret-token"}});
  EXPECT_EQ(res->status, 200);
}

TEST_F(ServerFixture, JobEndpointShowsSceneEventsAndResult) {
  start();
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5}}});
  const auto job_id = store().sweep_jobs(id).at(0).id;
  auto job = get_json("/v1/jobs/" + std::to_string(job_id));
  EXPECT_EQ(job.at("state"), "queued");
  EXPECT_EQ(job.at("scene").at("phi0"), 0.85);
  EXPECT_EQ(job.at("scene").at("L"), 200);  // defaults filled in: canonical scene
  EXPECT_TRUE(job.at("result").is_null());
  EXPECT_EQ(job.at("sweeps"), json::array({id}));
  EXPECT_GE(job.at("events").size(), 1u);
  work_all();
  job = get_json("/v1/jobs/" + std::to_string(job_id));
  EXPECT_EQ(job.at("state"), "done");
  EXPECT_EQ(job.at("attempts"), 1);
  EXPECT_EQ(job.at("result").at("status"), "flowing");  // f = 1e-5 is about twice f_c
  EXPECT_GE(job.at("events").size(), 3u);
}

// The keys of a sweep_jobs row are exactly the schema's (schema/responses.schema.json).

TEST_F(ServerFixture, SweepJobsListsQueuedJobsRightAfterSubmit) {
  start(std::string("tok"));  // reads need no token, as for every GET
  auto res = client().Post("/v1/sweeps", {{"Authorization", "Bearer tok"}}, grid_request().dump(), "application/json");
  ASSERT_EQ(res->status, 201) << res->body;
  const auto id = json::parse(res->body).at("id").get<std::int64_t>();
  const auto body = get_json("/v1/sweeps/" + std::to_string(id) + "/jobs");
  EXPECT_EQ(body.at("sweep_id"), id);
  expect_matches_jobs_schema(body);
  const auto& jobs = body.at("jobs");
  ASSERT_EQ(jobs.size(), 12u);  // 2 phi0 x 2 H x 3 f, no workers: all queued
  std::set<std::tuple<double, double, double>> points;
  std::int64_t previous = 0;
  for (const auto& job : jobs) {
    EXPECT_EQ(job.at("state"), "queued");
    EXPECT_GT(job.at("job_id").get<std::int64_t>(), previous);  // by job id
    previous = job.at("job_id").get<std::int64_t>();
    EXPECT_EQ(job.at("attempts"), 0);
    EXPECT_EQ(job.at("max_attempts"), 3);
    EXPECT_EQ(job.at("seed"), 1);
    EXPECT_TRUE(job.at("status").is_null());
    EXPECT_TRUE(job.at("Q").is_null());
    EXPECT_TRUE(job.at("reason").is_null());
    points.insert({job.at("phi0").get<double>(), job.at("H").get<double>(), job.at("f").get<double>()});
  }
  EXPECT_EQ(points.size(), 12u);
  EXPECT_TRUE(points.count({0.86, 200.0, 2e-5}));
  std::vector<std::int64_t> store_ids;
  for (const auto& job : store().sweep_jobs(id)) store_ids.push_back(job.id);
  EXPECT_EQ(ids_in_state(jobs, "queued"), store_ids);
}

TEST_F(ServerFixture, SweepJobsShowsFailedReasonsResultsAndFiltersByState) {
  start();
  const auto id = post_sweep(grid_request());
  const std::string base = "/v1/sweeps/" + std::to_string(id) + "/jobs";
  auto& s = store();
  const std::int64_t worker = s.register_worker("test", ::getpid());
  // The first claimed job goes unstable (the store fails it at once, no retry).
  const auto bad = s.claim(worker, 60.0);
  ASSERT_TRUE(bad);
  const json unstable = {
      {"status", "unstable"},
      {"Q", 0.0},
      {"Q_err", 0.0},
      {"particle_steps", 10},
      {"reason", "overlap_fraction = 0.7 beyond the limit 0.5 at step 42 (produce)"},
      {"unstable", {{"step", 42}, {"phase", "produce"}, {"quantity", "overlap_fraction"}, {"value", 0.7}}}};
  ASSERT_EQ(s.complete(bad->job_id, bad->token, unstable.dump()), jamflow::store::WriteOutcome::applied);
  // The second one is done with the synthetic material, the third is left running.
  const auto good = s.claim(worker, 60.0);
  ASSERT_TRUE(good);
  const json result = synthetic_result(json::parse(good->scene_json));
  ASSERT_EQ(s.complete(good->job_id, good->token, result.dump()), jamflow::store::WriteOutcome::applied);
  const auto running = s.claim(worker, 60.0);
  ASSERT_TRUE(running);

  const auto body = get_json(base);
  expect_matches_jobs_schema(body);
  const auto& jobs = body.at("jobs");
  ASSERT_EQ(jobs.size(), 12u);
  EXPECT_EQ(ids_in_state(jobs, "failed"), std::vector<std::int64_t>{bad->job_id});
  EXPECT_EQ(ids_in_state(jobs, "done"), std::vector<std::int64_t>{good->job_id});
  EXPECT_EQ(ids_in_state(jobs, "running"), std::vector<std::int64_t>{running->job_id});
  EXPECT_EQ(ids_in_state(jobs, "queued").size(), 9u);
  for (const auto& job : jobs) {
    const auto job_id = job.at("job_id").get<std::int64_t>();
    if (job_id == bad->job_id) {
      EXPECT_EQ(job.at("status"), "unstable");
      EXPECT_EQ(job.at("unstable_quantity"), "overlap_fraction");
      EXPECT_EQ(job.at("attempts"), 1);
      ASSERT_TRUE(job.at("reason").is_string()) << job.dump();
      EXPECT_NE(job.at("reason").get<std::string>().find("overlap_fraction = 0.7 beyond the limit 0.5"),
                std::string::npos)
          << job.dump();
    } else if (job_id == good->job_id) {
      EXPECT_EQ(job.at("status"), result.at("status"));
      EXPECT_EQ(job.at("Q"), result.at("Q"));
      EXPECT_EQ(job.at("Q_err"), result.at("Q_err"));
      EXPECT_TRUE(job.at("reason").is_null());
      EXPECT_TRUE(job.at("unstable_quantity").is_null());
    } else {
      EXPECT_TRUE(job.at("reason").is_null()) << job.dump();
    }
  }

  const auto failed = get_json(base + "?state=failed").at("jobs");
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].at("job_id"), bad->job_id);
  const auto some = get_json(base + "?state=running,done").at("jobs");
  ASSERT_EQ(some.size(), 2u);
  EXPECT_EQ(some[0].at("job_id"), std::min(good->job_id, running->job_id));
  EXPECT_EQ(some[1].at("job_id"), std::max(good->job_id, running->job_id));
  EXPECT_EQ(get_json(base + "?state=queued").at("jobs").size(), 9u);
  EXPECT_EQ(get_json(base + "?state=queued,queued").at("jobs").size(), 9u);
  EXPECT_TRUE(get_json(base + "?state=cancelled").at("jobs").empty());

  // The cancel shows too: the queued jobs become cancelled.
  ASSERT_EQ(client().Delete("/v1/sweeps/" + std::to_string(id))->status, 200);
  EXPECT_EQ(get_json(base + "?state=cancelled").at("jobs").size(), 9u);
  EXPECT_TRUE(get_json(base + "?state=queued").at("jobs").empty());
}

TEST_F(ServerFixture, SweepJobsRefusesBadStatesAndUnknownSweeps) {
  start();
  const auto id = post_sweep(grid_request());
  const std::string base = "/v1/sweeps/" + std::to_string(id) + "/jobs";
  for (const char* query : {"?state=bogus", "?state=", "?state=queued,,done", "?state=queued,Done", "?state=queued,"}) {
    const auto doc = get_json(base + query, 400);
    EXPECT_EQ(doc.at("field"), "state") << query;
    const std::string message = doc.at("error");
    EXPECT_NE(message.find("queued, running, done, failed, cancelled"), std::string::npos) << message;
  }
  EXPECT_NE(get_json(base + "?state=bogus", 400).at("error").get<std::string>().find("'bogus'"), std::string::npos);
  for (const char* path : {"/v1/sweeps/999/jobs", "/v1/sweeps/abc/jobs", "/v1/sweeps/0/jobs"}) {
    const auto doc = get_json(path, 404);
    EXPECT_EQ(doc.at("field"), "id") << path;
    EXPECT_NE(doc.at("error").get<std::string>().find("no "), std::string::npos) << doc.dump();
  }
  EXPECT_EQ(get_json("/v1/sweeps/999/jobs?state=bogus", 404).at("field"), "id");  // the sweep first
  auto res = client().Post(base, "{}", "application/json");
  EXPECT_EQ(res->status, 405);
  EXPECT_EQ(res->get_header_value("Allow"), "GET");
  EXPECT_EQ(store().metrics().jobs.queued, 12);  // refused requests change nothing
}

TEST_F(ServerFixture, CancelKeepsJobsSharedWithLiveSweeps) {
  start();
  const auto a = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5, 2e-5}}});
  const auto b = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {2e-5, 3e-5}}});
  auto res = client().Delete("/v1/sweeps/" + std::to_string(a));
  ASSERT_EQ(res->status, 200);
  auto doc = json::parse(res->body);
  EXPECT_EQ(doc.at("cancelled"), 1);
  EXPECT_EQ(doc.at("kept"), 1);
  res = client().Delete("/v1/sweeps/" + std::to_string(a));
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(json::parse(res->body).at("cancelled"), 0);
  const auto sweep_b = get_json("/v1/sweeps/" + std::to_string(b));
  EXPECT_EQ(sweep_b.at("counts").at("queued"), 2);
  EXPECT_FALSE(get_json("/v1/sweeps/" + std::to_string(a)).at("cancelled_at").is_null());
}

TEST_F(ServerFixture, ConcurrentOverlappingSubmissionsLoseAndDuplicateNothing) {
  start();
  constexpr int k_threads = 8, k_sweeps = 50;
  // Each sweep takes 3 forces from a pool of 20 (so sweeps overlap heavily) at 2 phi0.
  auto forces_of = [](int t, int i) {
    std::vector<double> f;
    for (int k = 0; k < 3; ++k) f.push_back(1e-6 * (1 + (t * 7 + i * 3 + k * 5) % 20));
    return f;
  };
  std::vector<std::thread> threads;
  std::vector<std::vector<std::pair<std::int64_t, std::int64_t>>> submitted(k_threads);  // (sweep id, jobs)
  std::atomic<int> failures{0};
  for (int t = 0; t < k_threads; ++t) {
    threads.emplace_back([&, t] {
      httplib::Client c("127.0.0.1", m_port);
      c.set_read_timeout(30, 0);
      for (int i = 0; i < k_sweeps; ++i) {
        const json body = {
            {"name", "t" + std::to_string(t)}, {"phi0", {0.85, 0.86}}, {"H", {100}}, {"f", forces_of(t, i)}};
        auto res = c.Post("/v1/sweeps", body.dump(), "application/json");
        if (!res || res->status != 201) {
          ++failures;
          continue;
        }
        const auto doc = json::parse(res->body);
        submitted[t].emplace_back(doc.at("id").get<std::int64_t>(), doc.at("jobs").get<std::int64_t>());
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);

  std::set<std::string> expected_scenes;
  for (int t = 0; t < k_threads; ++t) {
    for (int i = 0; i < k_sweeps; ++i) {
      for (double f : forces_of(t, i)) {
        for (double phi0 : {0.85, 0.86}) expected_scenes.insert(std::to_string(phi0) + "/" + std::to_string(f));
      }
    }
  }
  std::set<std::int64_t> all_jobs;
  std::set<std::string> hashes;
  std::size_t sweeps = 0;
  for (const auto& per_thread : submitted) {
    for (const auto& [id, jobs] : per_thread) {
      ++sweeps;
      const auto linked = store().sweep_jobs(id);
      EXPECT_EQ(static_cast<std::int64_t>(linked.size()), jobs);
      std::set<double> distinct;
      for (const auto& job : linked) {
        all_jobs.insert(job.id);
        hashes.insert(job.hash);
      }
    }
  }
  EXPECT_EQ(sweeps, static_cast<std::size_t>(k_threads * k_sweeps));
  EXPECT_EQ(all_jobs.size(), expected_scenes.size());  // every scene once
  EXPECT_EQ(hashes.size(), all_jobs.size());           // no two jobs for one scene
  EXPECT_EQ(store().metrics().jobs.total(), static_cast<std::int64_t>(expected_scenes.size()));
  EXPECT_EQ(get_json("/v1/sweeps").at("sweeps").size(), static_cast<std::size_t>(k_threads * k_sweeps));
}

TEST(ServerProcess, SigtermStopsCleanly) {
  const fs::path dir = fs::temp_directory_path() / ("jamflow_server_proc_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  { std::ofstream(dir / "token") << "tok\n"; }
  int out[2];
  ASSERT_EQ(::pipe(out), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::close(out[0]);
    const std::string db = (dir / "db.sqlite").string(), data = (dir / "data").string(),
                      token = (dir / "token").string();
    ::execl(JAMFLOW_SERVER_EXE, JAMFLOW_SERVER_EXE, "--db", db.c_str(), "--data", data.c_str(), "--port", "0",
            "--token-file", token.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(out[1]);
  FILE* stream = ::fdopen(out[0], "r");
  char line[256] = {0};
  ASSERT_NE(std::fgets(line, sizeof line, stream), nullptr);
  const std::string text(line);
  const auto colon = text.rfind(':');
  ASSERT_NE(colon, std::string::npos) << text;
  const int port = std::stoi(text.substr(colon + 1));
  httplib::Client c("127.0.0.1", port);
  auto res = c.Get("/healthz");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  res = c.Post("/v1/sweeps", {{"Authorization", "Bearer tok"}}, grid_request().dump(), "application/json");
  EXPECT_EQ(res->status, 201);
  ::kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::fclose(stream);
  // The database is intact and holds the sweep.
  auto store = jamflow::store::JobStore::open((dir / "db.sqlite").string());
  EXPECT_EQ(store.integrity_check(), "ok");
  EXPECT_EQ(store.list_sweeps().size(), 1u);
  fs::remove_all(dir);
}

// Issue 17, finding 9: strtod took hex floats; only the first of repeated parameters was checked.
TEST_F(ServerFixture, QueryNumbersAreDecimalAndGivenOnce) {
  start();
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {0, 1e-5}}});
  work_all();
  const std::string base = "/v1/sweeps/" + std::to_string(id);
  for (const char* query : {"/collapse?phi_c=0x0.8p0", "/collapse?phi_c=0x1p-1", "/collapse?phi_c=inf",
                            "/collapse?phi_c=0.8&phi_c=0.9", "/pressure?fit_min=0x1p-3", "/collapse?phi_c=%200.8"}) {
    const auto doc = get_json(base + query, 400);
    EXPECT_NE(doc.at("error").get<std::string>().find("decimal number"), std::string::npos) << query << doc.dump();
  }
  EXPECT_EQ(get_json(base + "/collapse?phi_c=0x0.8p0", 400).at("field"), "phi_c");
  get_json(base + "/collapse?phi_c=0.8");
  get_json(base + "/collapse?phi_c=8e-1");
}

TEST_F(ServerFixture, EveryRepeatedStateIsChecked) {
  start();
  const auto id = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5, 2e-5}}});
  const std::string base = "/v1/sweeps/" + std::to_string(id) + "/jobs";
  const auto doc = get_json(base + "?state=done&state=bogus", 400);
  EXPECT_EQ(doc.at("field"), "state");
  EXPECT_NE(doc.at("error").get<std::string>().find("'bogus'"), std::string::npos);
  EXPECT_EQ(get_json(base + "?state=done&state=queued").at("jobs").size(), 2u);
}

// Issue 17, finding 9: the name limit counted bytes.
TEST_F(ServerFixture, NameLimitCountsCharacters) {
  start();
  std::string name;
  for (int i = 0; i < 200; ++i) name += "\xc3\xa9";  // 200 x U+00E9, 400 bytes
  post_sweep({{"name", name}, {"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5}}});
  name += "\xc3\xa9";
  auto res = client().Post("/v1/sweeps", json{{"name", name}, {"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5}}}.dump(),
                           "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_EQ(json::parse(res->body).at("field"), "name");
}

// Issue 17, finding 9: kept counted done jobs although it stands for jobs that keep running.
TEST_F(ServerFixture, CancelKeptCountsOnlyJobsAnotherSweepStillNeeds) {
  start();
  const auto done = post_sweep({{"phi0", {0.85}}, {"H", {100}}, {"f", {1e-5, 2e-5}}});
  work_all();
  auto res = client().Delete("/v1/sweeps/" + std::to_string(done));
  ASSERT_TRUE(res);
  auto doc = json::parse(res->body);
  EXPECT_EQ(doc.at("kept"), 0) << doc.dump();
  EXPECT_EQ(doc.at("cancelled"), 0);
  EXPECT_EQ(doc.at("stopping"), 0);
}
