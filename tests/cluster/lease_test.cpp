// The lease API and jamflow-worker over HTTP: a real jamflow-server on a loopback port, real
// worker processes leasing jobs with --server, a real SQLite file checked for exactly-once
// completion and integrity after kill -9 of a worker tree and of the server itself.
#include <gtest/gtest.h>

#include <httplib.h>

#include <filesystem>
#include <memory>
#include <thread>

#include "cluster_test_support.hpp"
#include "jamflow/hash.hpp"

namespace jamflow {
namespace {

using cluster_testing::Child;
using cluster_testing::exactly_once_problems;
using cluster_testing::listening_port;
using store::JobState;
using store::JobStore;
using store::testing::read_text;
using store::testing::TempDir;
using store::testing::tiny_scene;
using store::testing::wait_until;
using store::testing::write_text;

constexpr const char* k_token = "cluster-test-token-5f2c";

class LeaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    write_text(token_file(), std::string(k_token) + "\n");
    std::filesystem::permissions(token_file(),
                                 std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  }

  std::string db() const { return m_dir.file("jobs.db"); }
  std::string token_file() const { return m_dir.file("token"); }
  std::string server_log() const { return m_dir.file("server.log"); }
  std::string worker_log(const std::string& name) const { return m_dir.file(name + ".log"); }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(m_port); }

  // Starts the server (on the previous port when restarting); returns false when it did not listen.
  bool start_server(const std::vector<std::string>& extra = {}, bool with_token = true) {
    std::vector<std::string> argv = {
        JAMFLOW_SERVER_BIN, "--db", db(), "--data", m_dir.file("server-data"), "--port", std::to_string(m_port),
        "--search-poll-ms", "100"};
    if (with_token) argv.insert(argv.end(), {"--token-file", token_file()});
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::filesystem::remove(server_log());
    m_server = std::make_unique<Child>(argv, server_log());
    const std::optional<int> port = listening_port(server_log(), 20.0);
    if (!port) return false;
    m_port = *port;
    return true;
  }

  std::unique_ptr<Child> start_worker(const std::string& name, int procs, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {JAMFLOW_WORKER_BIN, "work",
                                     "--server",         url(),
                                     "--token-file",     token_file(),
                                     "--data",           m_dir.file(name + "-data"),
                                     "--procs",          std::to_string(procs),
                                     "--poll-seconds",   "0.05"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return std::make_unique<Child>(argv, worker_log(name));
  }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", m_port);
    c.set_bearer_token_auth(k_token);
    return c;
  }

  TempDir m_dir;
  int m_port = 0;
  std::unique_ptr<Child> m_server;
};

TEST_F(LeaseTest, TwoWorkerTreesOverHttpDrainASweepEachJobDoneExactlyOnce) {
  ASSERT_TRUE(start_server()) << read_text(server_log());
  JobStore store = JobStore::open(db());
  std::vector<std::string> scenes;
  for (int i = 0; i < 8; ++i) scenes.push_back(tiny_scene(0.002 * (i % 4 + 1), 1 + i / 4));
  const auto sweep = store.submit_sweep({"drain", "{}", 0, 3, scenes});
  auto a = start_worker("a", 2, {"--idle-exit"});
  auto b = start_worker("b", 1, {"--idle-exit"});
  ASSERT_TRUE(a->exited_cleanly(60.0)) << read_text(worker_log("a"));
  ASSERT_TRUE(b->exited_cleanly(30.0)) << read_text(worker_log("b"));
  EXPECT_EQ(exactly_once_problems(store, sweep.sweep_id), "");
  // Each family was prepared once and every job's result names the preparation it started from.
  for (const auto& family : store.list_families()) EXPECT_FALSE(family.prepared_path.empty());
  EXPECT_TRUE(std::filesystem::is_empty(m_dir.file("a-data") + "/spool")) << "every result was acknowledged";
  EXPECT_NE(read_text(worker_log("b")).find(url()), std::string::npos) << "the worker names the server it leases from";
}

TEST_F(LeaseTest, EveryWriteIsFencedOnTheLeaseTokenAndStatesCarryAContentHash) {
  ASSERT_TRUE(start_server()) << read_text(server_log());
  JobStore store = JobStore::open(db());
  store.submit_sweep({"fence", "{}", 0, 3, {tiny_scene(0.01)}});
  httplib::Client http = client();

  httplib::Client anonymous("127.0.0.1", m_port);
  auto refused = anonymous.Post("/v1/leases/claim", R"({"worker_id":1,"lease_seconds":5})", "application/json");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 401) << refused->body;
  auto unauthenticated_get = anonymous.Get("/v1/leases/backlog");
  ASSERT_TRUE(unauthenticated_get);
  EXPECT_EQ(unauthenticated_get->status, 401) << "GETs of the lease API are authenticated too";

  auto worker = http.Post("/v1/leases/workers", R"({"host":"node7","pid":42})", "application/json");
  ASSERT_TRUE(worker);
  ASSERT_EQ(worker->status, 201) << worker->body;
  const auto worker_id = nlohmann::json::parse(worker->body).at("worker_id").get<std::int64_t>();
  auto bad_lease = http.Post("/v1/leases/claim", nlohmann::json{{"worker_id", worker_id}, {"lease_seconds", -1}}.dump(),
                             "application/json");
  ASSERT_TRUE(bad_lease);
  EXPECT_EQ(bad_lease->status, 400);
  EXPECT_EQ(nlohmann::json::parse(bad_lease->body).at("field"), "lease_seconds") << bad_lease->body;

  auto claimed = http.Post("/v1/leases/claim", nlohmann::json{{"worker_id", worker_id}, {"lease_seconds", 30}}.dump(),
                           "application/json");
  ASSERT_TRUE(claimed);
  ASSERT_EQ(claimed->status, 200) << claimed->body;
  const nlohmann::json lease = nlohmann::json::parse(claimed->body).at("lease");
  ASSERT_FALSE(lease.is_null());
  EXPECT_EQ(lease.at("scene").at("f"), 0.01);
  const std::string job = std::to_string(lease.at("job_id").get<std::int64_t>());
  const std::string token = lease.at("token");

  auto wrong = http.Post("/v1/leases/" + job + "/heartbeat",
                         nlohmann::json{{"token", "not-the-token"}, {"lease_seconds", 30}}.dump(), "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 409) << wrong->body;
  auto right = http.Post("/v1/leases/" + job + "/heartbeat",
                         nlohmann::json{{"token", token}, {"progress", {{"steps", 7}}}, {"lease_seconds", 30}}.dump(),
                         "application/json");
  ASSERT_TRUE(right);
  EXPECT_EQ(right->status, 200) << right->body;
  EXPECT_EQ(nlohmann::json::parse(store.get_job(std::stoll(job))->job.progress_json).at("steps"), 7);

  // A checkpoint: refused when its content hash does not match, stored and returned when it does.
  const std::string bytes = "checkpoint bytes \x01\x02\x03";
  httplib::Headers damaged = {{"X-Content-Hash", hash128_hex("other bytes")}};
  auto rejected =
      http.Put("/v1/leases/" + job + "/checkpoint?token=" + token, damaged, bytes, "application/octet-stream");
  ASSERT_TRUE(rejected);
  EXPECT_EQ(rejected->status, 422) << rejected->body;
  httplib::Headers good = {{"X-Content-Hash", hash128_hex(bytes)}};
  auto stored = http.Put("/v1/leases/" + job + "/checkpoint?token=" + token, good, bytes, "application/octet-stream");
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->status, 200) << stored->body;
  auto fetched = http.Get("/v1/leases/" + job + "/checkpoint?token=" + token);
  ASSERT_TRUE(fetched);
  EXPECT_EQ(fetched->body, bytes);
  EXPECT_EQ(fetched->get_header_value("X-Content-Hash"), hash128_hex(bytes));
  auto stranger = http.Get("/v1/leases/" + job + "/checkpoint?token=nope");
  ASSERT_TRUE(stranger);
  EXPECT_EQ(stranger->status, 409) << "a state is served only to the lease holder";

  // A result the server's check against schema/result.schema.json accepts.
  const std::string result = R"({"status":"flowing","stop_reason":"steady","N":10,"phi0":0.85,"Q":0.5,"Q_err":0.01,
    "plate_pressure":1.0,"virial_pressure":1.0,"force_balance":null,"velocity_profile":{},"packing_profile":{},
    "stress_profile":{},"steps":10,"sim_time":1.0,"wall_seconds":0.1,"particle_steps":10,
    "particle_steps_per_s":100.0,"provenance":{},"scene":{"phi0":0.01,"H":10,"f":0.01}})";
  auto done = http.Post("/v1/leases/" + job + "/complete", R"({"token":")" + token + R"(","result":)" + result + "}",
                        "application/json");
  ASSERT_TRUE(done);
  EXPECT_EQ(done->status, 200) << done->body;
  auto again = http.Post("/v1/leases/" + job + "/complete", R"({"token":")" + token + R"(","result":)" + result + "}",
                         "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409) << "a second completion on the same lease changes nothing";
  auto release = http.Post("/v1/leases/" + job + "/release", R"({"token":")" + token + R"(","reason":"late"})",
                           "application/json");
  ASSERT_TRUE(release);
  EXPECT_EQ(release->status, 409);
  EXPECT_EQ(store.get_job(std::stoll(job))->job.state, JobState::done);
  EXPECT_EQ(store.integrity_check(), "ok");
}

TEST_F(LeaseTest, TheLeaseApiIsRefusedOnANonLoopbackAddressWithoutAToken) {
  ASSERT_TRUE(start_server({"--bind", "0.0.0.0", "--allow-unauthenticated-remote"}, false)) << read_text(server_log());
  httplib::Client http("127.0.0.1", m_port);
  auto leases = http.Get("/v1/leases/backlog");
  ASSERT_TRUE(leases);
  EXPECT_EQ(leases->status, 403) << leases->body;
  EXPECT_NE(leases->body.find("--token-file"), std::string::npos) << leases->body;
  auto health = http.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200) << "only the lease API is refused";
}

TEST_F(LeaseTest, AJobOfAKilledNodeResumesOnAnotherNodeFromItsUploadedCheckpoint) {
  ASSERT_TRUE(start_server()) << read_text(server_log());
  // Long enough that node1 is killed in the middle: about 3 s here, at least 10000 time units.
  const std::string scene = tiny_scene(0.01, 7, store::testing::stop_time_lasting(3.0, 10000.0));
  write_text(m_dir.file("scene.json"), scene);
  Child reference({JAMFLOW_WORKER_BIN, "run", m_dir.file("scene.json"), "--out", m_dir.file("reference.json")},
                  m_dir.file("reference.log"));
  JobStore store = JobStore::open(db());
  const auto sweep = store.submit_sweep({"resume", "{}", 0, 3, {scene}});
  const std::int64_t job_id = sweep.job_ids[0];
  auto first = start_worker("node1", 1, {"--lease-seconds", "1.5", "--checkpoint-every", "0.1"});
  const std::string server_checkpoint = m_dir.file("server-data") + "/" + store.get_job(job_id)->job.hash + ".ckpt";
  ASSERT_TRUE(wait_until(
      [&] {
        const auto job = store.get_job(job_id)->job;
        return std::filesystem::exists(server_checkpoint) &&
               nlohmann::json::parse(job.progress_json).value("production_time", 0.0) > 0.0;
      },
      30.0))
      << read_text(worker_log("node1"));
  first->kill_group();  // the node is gone: nothing releases the job
  first->wait(5.0);

  auto second = start_worker("node2", 1, {"--idle-exit", "--lease-seconds", "1.5", "--checkpoint-every", "0.1"});
  ASSERT_TRUE(second->exited_cleanly(60.0)) << read_text(worker_log("node2"));
  const auto detail = *store.get_job(job_id);
  std::string history;
  for (const auto& event : detail.events) history += event.to_state + ": " + event.reason + "\n";
  EXPECT_NE(history.find("expired"), std::string::npos) << history;
  EXPECT_NE(history.find("resumed from checkpoint at produce"), std::string::npos) << history;
  EXPECT_EQ(exactly_once_problems(store, sweep.sweep_id), "");
  ASSERT_TRUE(reference.exited_cleanly(60.0));
  EXPECT_EQ(store::testing::physics_of(detail.job.result_json),
            store::testing::physics_of(read_text(m_dir.file("reference.json"))))
      << "the resumed run is bit-identical to an uninterrupted one";
}

TEST_F(LeaseTest, ResultsFinishedWhileTheServerIsDownArriveWhenItIsBack) {
  ASSERT_TRUE(start_server()) << read_text(server_log());
  JobStore store = JobStore::open(db());
  std::vector<std::string> scenes;
  // Flowing runs of their own families, about 2 s each: a run still computes when the server
  // dies (a run that jams, or a fixed length on a fast host, could end in 10 ms, before it).
  const double stop_time = store::testing::stop_time_lasting(2.0, 4000.0);
  for (int i = 0; i < 4; ++i) scenes.push_back(tiny_scene(0.01, 3 + i, stop_time));
  const auto sweep = store.submit_sweep({"outage", "{}", 0, 3, scenes});
  auto worker = start_worker("w", 2, {"--idle-exit", "--lease-seconds", "20"});
  // Killed once a run is computing (a job starts only while the server answers: it fetches its
  // checkpoint or prepared state first); from then on the run needs no server until its end.
  ASSERT_TRUE(wait_until(
      [&] {
        const std::string log = read_text(worker_log("w"));
        return log.find("starts from the prepared state") != std::string::npos ||
               log.find("prepared family") != std::string::npos;
      },
      30.0))
      << read_text(worker_log("w"));
  m_server->signal(SIGKILL);
  m_server->wait(5.0);
  // Down long enough for the running jobs to finish with nobody to take their results.
  ASSERT_TRUE(wait_until([&] { return read_text(worker_log("w")).find("result kept in") != std::string::npos; }, 30.0))
      << read_text(worker_log("w"));
  std::this_thread::sleep_for(std::chrono::seconds(3));
  ASSERT_TRUE(start_server()) << read_text(server_log());
  ASSERT_TRUE(worker->exited_cleanly(60.0)) << read_text(worker_log("w"));
  EXPECT_EQ(exactly_once_problems(store, sweep.sweep_id), "");
  EXPECT_TRUE(std::filesystem::is_empty(m_dir.file("w-data") + "/spool")) << "every spooled result was delivered";
}

}  // namespace
}  // namespace jamflow
