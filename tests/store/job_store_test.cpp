// The job store on real SQLite files: migrations, dedupe, leases and fencing, cancellation.
#include "jamflow/store/job_store.hpp"

#include <gtest/gtest.h>

#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <memory>
#include <thread>

#include "jamflow/scene.hpp"
#include "store_test_support.hpp"

namespace jamflow::store {
namespace {

using testing::TempDir;
using testing::tiny_scene;

int count_events(const JobDetail& detail, const std::string& to_state) {
  int count = 0;
  for (const JobEvent& event : detail.events) count += event.to_state == to_state ? 1 : 0;
  return count;
}

std::string fake_result(const std::string& status, double relaxed_pressure = 0.05) {
  nlohmann::json result = {
      {"status", status}, {"particle_steps", 1000}, {"Q", 0.5}, {"relaxed", {{"plate_pressure", relaxed_pressure}}}};
  if (status == "unstable") result["reason"] = "step_displacement = 0.5 beyond the limit 0.25 at step 120 (produce)";
  return result.dump();
}

TEST(JobStore, OpenAppliesMigrationsOnceAndReopens) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  {
    JobStore store = JobStore::open(path);
    EXPECT_EQ(store.integrity_check(), "ok");
    store.submit_sweep({"first", "{}", 0, 3, {tiny_scene(0.01)}});
  }
  JobStore store = JobStore::open(path);  // migrations already applied: nothing to redo
  EXPECT_EQ(store.list_sweeps().size(), 1u);
  EXPECT_GE(JobStore::schema_version(), 1);
}

TEST(JobStore, RefusesANewerSchema) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  { JobStore::open(path); }
  {  // what a newer build would leave behind
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(raw, "PRAGMA user_version = 999", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(raw);
  }
  try {
    JobStore::open(path);
    FAIL() << "opened a database with a newer schema";
  } catch (const StoreError& error) {
    EXPECT_NE(std::string(error.what()).find("newer"), std::string::npos) << error.what();
  }
}

TEST(JobStore, SubmitValidatesScenesAndNamesTheField) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  try {
    store.submit_sweep({"bad", "{}", 0, 3, {tiny_scene(0.01), R"({"phi0": 1.2, "H": 6, "f": 0.01})"}});
    FAIL() << "accepted phi0 = 1.2";
  } catch (const SceneError& error) {
    EXPECT_EQ(error.field(), "scenes[1].phi0");
  }
  EXPECT_THROW(store.submit_sweep({"bad", "{}", -1, 3, {tiny_scene(0.01)}}), std::invalid_argument);
  EXPECT_THROW(store.submit_sweep({"empty", "{}", 0, 3, {}}), std::invalid_argument);
  EXPECT_TRUE(store.list_sweeps().empty());  // nothing half-written
}

TEST(JobStore, DedupesByCanonicalSceneHash) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  // The same scene written twice, once with a default spelled out and keys reordered.
  const std::string a = tiny_scene(0.01);
  nlohmann::json same = nlohmann::json::parse(a);
  same["eta"] = 1.0;
  const SubmitResult first = store.submit_sweep({"one", "{}", 0, 3, {a, same.dump(), tiny_scene(0.02)}});
  EXPECT_EQ(first.jobs, 2);
  EXPECT_EQ(first.reused, 0);
  ASSERT_EQ(first.job_ids.size(), 3u);
  EXPECT_EQ(first.job_ids[0], first.job_ids[1]);
  const SubmitResult second = store.submit_sweep({"two", "{}", 5, 3, {a, tiny_scene(0.03)}});
  EXPECT_EQ(second.jobs, 2);
  EXPECT_EQ(second.reused, 1);
  EXPECT_EQ(second.job_ids[0], first.job_ids[0]);
  EXPECT_EQ(store.get_job(first.job_ids[0])->job.priority, 5);  // raised by the second sweep
  EXPECT_EQ(store.get_job(first.job_ids[0])->sweep_ids.size(), 2u);
  EXPECT_EQ(store.metrics().jobs.queued, 3);
}

TEST(JobStore, ClaimHeartbeatCompleteAndFamilyPressure) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const SubmitResult sweep = store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  const std::int64_t worker = store.register_worker("host", 42);
  std::optional<Lease> lease = store.claim(worker, 30.0);
  ASSERT_TRUE(lease);
  EXPECT_EQ(lease->job_id, sweep.job_ids[0]);
  EXPECT_EQ(lease->attempt, 1);
  EXPECT_FALSE(store.claim(worker, 30.0));  // nothing else queued
  EXPECT_EQ(store.heartbeat(lease->job_id, lease->token, R"({"steps":10})", 30.0), HeartbeatVerdict::proceed);
  EXPECT_EQ(store.get_job(lease->job_id)->job.progress_json, R"({"steps":10})");
  EXPECT_EQ(store.complete(lease->job_id, lease->token, fake_result("flowing", 0.0512)), WriteOutcome::applied);
  const JobDetail done = *store.get_job(lease->job_id);
  EXPECT_EQ(done.job.state, JobState::done);
  EXPECT_FALSE(done.job.result_json.empty());
  EXPECT_EQ(store.get_sweep(sweep.sweep_id)->particle_steps_done, 1000);
  const std::optional<FamilyInfo> family = store.get_family(lease->family_hash);
  ASSERT_TRUE(family);
  EXPECT_DOUBLE_EQ(family->relaxed_plate_pressure.value_or(0.0), 0.0512);
  EXPECT_DOUBLE_EQ(family->phi0, 0.8);
  // Completing twice is fenced: the lease ended.
  EXPECT_EQ(store.complete(lease->job_id, lease->token, fake_result("flowing")), WriteOutcome::lease_lost);
  EXPECT_EQ(store.metrics().workers_alive, 1);
}

// Readers have their own connections under WAL (issue 14): a read does not queue behind a write
// that waits for the database's write lock, and it sees every write committed before it.
TEST(JobStore, ReadsDoNotWaitForAWriteStuckBehindAnotherWriter) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"), 3000, 4);
  const SubmitResult sweep = store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  const std::int64_t worker = store.register_worker("host", 1);
  // Another process's writer holds the write lock (BEGIN IMMEDIATE on its own connection).
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(dir.file("queue.db").c_str(), &other), SQLITE_OK);
  std::unique_ptr<sqlite3, decltype(&sqlite3_close)> other_owner(other, &sqlite3_close);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);

  std::atomic<bool> claim_returned{false};
  std::optional<Lease> lease;
  std::thread claimer([&] {  // a write: waits (busy timeout) for the other writer, holding the store's writer
    try {
      lease = store.claim(worker, 30.0);
    } catch (const StoreError&) {  // busy past the timeout: the reads below would have waited for it
    }
    claim_returned = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the claim start waiting
  const std::optional<SweepInfo> read = store.get_sweep(sweep.sweep_id);
  const std::vector<JobInfo> jobs = store.sweep_jobs(sweep.sweep_id);
  const Metrics metrics = store.metrics();
  EXPECT_FALSE(claim_returned) << "the reads waited for the stuck write (one shared connection)";
  ASSERT_TRUE(read);
  EXPECT_EQ(read->counts.queued, 1);
  EXPECT_EQ(jobs.size(), 1U);
  EXPECT_EQ(metrics.jobs.queued, 1);

  ASSERT_EQ(sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  claimer.join();
  ASSERT_TRUE(lease) << "the claim goes through once the other writer is gone";
  // The claim just committed on the writer: a read right after it, on a read connection, sees it.
  EXPECT_EQ(store.get_job(lease->job_id)->job.state, JobState::running);
  EXPECT_EQ(store.held_lease(lease->job_id, lease->token)->job_id, lease->job_id);
  EXPECT_EQ(store.integrity_check(), "ok");
}

TEST(JobStore, ReadConnectionsOutOfRangeAreRefusedByName) {
  TempDir dir;
  try {
    JobStore::open(dir.file("queue.db"), 1000, -1);
    FAIL() << "read_connections -1 was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("read_connections must be in [0, 1024]"), std::string::npos)
        << error.what();
  }
  // 0: every read through the writer's connection, which still answers.
  JobStore shared = JobStore::open(dir.file("queue.db"), 1000, 0);
  const SubmitResult sweep = shared.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  EXPECT_EQ(shared.get_sweep(sweep.sweep_id)->counts.queued, 1);
}

// A read connection goes back to the pool between reads holding no snapshot: the one connection
// of a pool of 1, reused by every read, sees each write committed on the writer before the read.
TEST(JobStore, AReusedReadConnectionSeesEveryLaterCommit) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"), 3000, 1);
  const SubmitResult sweep = store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  EXPECT_EQ(store.get_sweep(sweep.sweep_id)->counts.queued, 1);
  const std::optional<Lease> lease = store.claim(store.register_worker("host", 1), 30.0);
  ASSERT_TRUE(lease);
  EXPECT_EQ(store.get_sweep(sweep.sweep_id)->counts.running, 1);
  EXPECT_EQ(store.sweep_jobs(sweep.sweep_id).at(0).state, JobState::running);
  ASSERT_EQ(store.complete(lease->job_id, lease->token, fake_result("flowing", 0.05)), WriteOutcome::applied);
  EXPECT_EQ(store.get_sweep(sweep.sweep_id)->counts.done, 1);
  EXPECT_EQ(store.metrics().jobs.done, 1);
  EXPECT_FALSE(store.held_lease(lease->job_id, lease->token)) << "a read saw the lease after its completion";
}

// A read connection is opened only on the file the store's writer has open. Once the path names
// another database (renamed over it) or nothing (deleted), a reader opened there would read a
// different file (with the old file's -wal beside it): reads go through the writer's connection.
TEST(JobStore, ReadsNeverOpenAFileThatReplacedTheStoresDatabase) {
  TempDir dir;
  // A store with one sweep, its pages checkpointed into the file (so a reader of the path reads
  // the file at the path, not the old -wal's copy), and no read yet (its pool has no connection).
  const auto store_with_one_sweep = [](const std::string& path) {
    JobStore store = JobStore::open(path, 1000, 2);
    store.submit_sweep({"mine", "{}", 0, 3, {tiny_scene(0.01)}});
    sqlite3* raw = nullptr;
    EXPECT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    std::unique_ptr<sqlite3, decltype(&sqlite3_close)> owner(raw, &sqlite3_close);
    EXPECT_EQ(sqlite3_exec(raw, "PRAGMA wal_checkpoint(TRUNCATE)", nullptr, nullptr, nullptr), SQLITE_OK);
    return store;
  };
  const auto names = [](JobStore& store) {
    std::vector<std::string> out;
    for (const SweepInfo& sweep : store.list_sweeps()) out.push_back(sweep.name);
    return out;
  };

  const std::string path = dir.file("queue.db");
  JobStore replaced = store_with_one_sweep(path);
  {
    JobStore other = JobStore::open(dir.file("other.db"), 1000, 0);
    other.submit_sweep({"theirs", "{}", 0, 3, {tiny_scene(0.02)}});
    other.submit_sweep({"theirs too", "{}", 0, 3, {tiny_scene(0.03)}});
  }
  ASSERT_EQ(std::rename(dir.file("other.db").c_str(), path.c_str()), 0);
  EXPECT_EQ(names(replaced), std::vector<std::string>{"mine"}) << "a read opened the file renamed over the database";
  EXPECT_EQ(replaced.metrics().jobs.queued, 1);
  EXPECT_EQ(replaced.integrity_check(), "ok");

  const std::string deleted_path = dir.file("deleted.db");
  JobStore deleted = store_with_one_sweep(deleted_path);
  ASSERT_EQ(std::remove(deleted_path.c_str()), 0);
  EXPECT_EQ(names(deleted), std::vector<std::string>{"mine"}) << "the store's own (deleted) file no longer answered";
}

// A worker whose lease expired and was taken over cannot write anything (fencing by token).
TEST(JobStore, StaleWorkerCannotWriteAfterTakeover) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  const std::int64_t stale_worker = store.register_worker("host", 1);
  const std::int64_t fresh_worker = store.register_worker("host", 2);
  const Lease stale = *store.claim(stale_worker, 0.2);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::optional<Lease> fresh = store.claim(fresh_worker, 30.0);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->job_id, stale.job_id);
  EXPECT_EQ(fresh->attempt, 2);
  EXPECT_NE(fresh->token, stale.token);

  EXPECT_EQ(store.heartbeat(stale.job_id, stale.token, "{}", 30.0), HeartbeatVerdict::lease_lost);
  EXPECT_EQ(store.complete(stale.job_id, stale.token, fake_result("flowing", 9.0)), WriteOutcome::lease_lost);
  EXPECT_EQ(store.fail(stale.job_id, stale.token, "stale", true), WriteOutcome::lease_lost);
  EXPECT_EQ(store.release(stale.job_id, stale.token, "stale"), WriteOutcome::lease_lost);
  EXPECT_EQ(store.note(stale.job_id, stale.token, "stale"), WriteOutcome::lease_lost);
  EXPECT_EQ(store.get_job(stale.job_id)->job.owner, std::to_string(fresh_worker));

  EXPECT_EQ(store.complete(fresh->job_id, fresh->token, fake_result("flowing", 0.05)), WriteOutcome::applied);
  const JobDetail detail = *store.get_job(stale.job_id);
  EXPECT_EQ(detail.job.state, JobState::done);
  EXPECT_EQ(nlohmann::json::parse(detail.job.result_json)["relaxed"]["plate_pressure"], 0.05);
  EXPECT_EQ(count_events(detail, "done"), 1);
  EXPECT_EQ(count_events(detail, "queued"), 2);  // created, then the expired lease
}

TEST(JobStore, ReleaseDoesNotCountAnAttemptAndFailuresDo) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  store.submit_sweep({"s", "{}", 0, 2, {tiny_scene(0.01)}});
  const std::int64_t worker = store.register_worker("host", 1);
  Lease lease = *store.claim(worker, 30.0);
  EXPECT_EQ(store.release(lease.job_id, lease.token, "SIGTERM"), WriteOutcome::applied);
  EXPECT_EQ(store.get_job(lease.job_id)->job.attempts, 0);
  EXPECT_EQ(store.get_job(lease.job_id)->job.state, JobState::queued);

  lease = *store.claim(worker, 30.0);
  EXPECT_EQ(lease.attempt, 1);
  EXPECT_EQ(store.fail(lease.job_id, lease.token, "disk full", true), WriteOutcome::applied);
  EXPECT_EQ(store.get_job(lease.job_id)->job.state, JobState::queued);
  lease = *store.claim(worker, 30.0);
  EXPECT_EQ(lease.attempt, 2);
  EXPECT_EQ(store.fail(lease.job_id, lease.token, "disk full again", true), WriteOutcome::applied);
  const JobInfo job = store.get_job(lease.job_id)->job;
  EXPECT_EQ(job.state, JobState::failed);  // max_attempts = 2 reached
  EXPECT_EQ(job.last_error, "disk full again");
  EXPECT_FALSE(store.claim(worker, 30.0));
}

TEST(JobStore, UnstableResultFailsAtOnceAndResubmitDoesNotRerunIt) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}});
  const std::int64_t worker = store.register_worker("host", 1);
  const Lease lease = *store.claim(worker, 30.0);
  EXPECT_EQ(store.complete(lease.job_id, lease.token, fake_result("unstable")), WriteOutcome::applied);
  const JobInfo job = store.get_job(lease.job_id)->job;
  EXPECT_EQ(job.state, JobState::failed);
  EXPECT_EQ(job.attempts, 1);
  EXPECT_NE(job.last_error.find("step_displacement"), std::string::npos) << job.last_error;
  const SubmitResult again = store.submit_sweep({"again", "{}", 0, 3, {tiny_scene(0.01)}});
  EXPECT_EQ(again.reused, 1);
  EXPECT_EQ(store.get_job(lease.job_id)->job.state, JobState::failed);  // deterministic: not queued again
}

TEST(JobStore, ListSweepJobsShowsEveryStateWithReasonsAndFcSearchChildren) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const SubmitResult parent = store.submit_sweep(
      {"search", R"({"fc_search": {"rel_tol": 0.05}})", 0, 3, {tiny_scene(0.0, 7), tiny_scene(0.01, 7)}});
  SweepSubmission round{"search/fc_search", "{}", 0, 3, {tiny_scene(0.02, 7)}};
  round.parent_id = parent.sweep_id;
  const SubmitResult child = store.submit_sweep(round);
  const SubmitResult other = store.submit_sweep({"other", "{}", 0, 3, {tiny_scene(0.03, 7)}});
  // The store reads no request JSON: a request naming a parent there makes no child.
  store.submit_sweep(
      {"stray", "{\"fc_search_parent\": " + std::to_string(parent.sweep_id) + "}", 0, 3, {tiny_scene(0.04, 7)}});

  // Right after the submit: everything queued, nothing failed, no result fields.
  auto rows = store.list_sweep_jobs(parent.sweep_id);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].id, parent.job_ids[0]);
  EXPECT_EQ(rows[1].id, parent.job_ids[1]);
  EXPECT_EQ(rows[2].id, child.job_ids[0]);
  for (const auto& row : rows) {
    EXPECT_EQ(row.state, JobState::queued);
    EXPECT_EQ(row.attempts, 0);
    EXPECT_EQ(row.max_attempts, 3);
    EXPECT_EQ(row.seed, std::optional<std::int64_t>(7));
    EXPECT_DOUBLE_EQ(row.phi0, 0.8);
    EXPECT_DOUBLE_EQ(row.H, 6.0);
    EXPECT_TRUE(row.status.empty());
    EXPECT_FALSE(row.Q);
    EXPECT_TRUE(row.last_error.empty());
  }
  EXPECT_DOUBLE_EQ(rows[2].f, 0.02);
  EXPECT_EQ(store.list_sweep_jobs(other.sweep_id).size(), 1u);  // the stray sweep is not its child
  EXPECT_TRUE(store.list_sweep_jobs(9999).empty());

  // Claims go by job id at equal priority: the first done, the second unstable.
  const std::int64_t worker = store.register_worker("host", 1);
  const Lease first = *store.claim(worker, 30.0);
  ASSERT_EQ(first.job_id, parent.job_ids[0]);
  nlohmann::json done = {{"status", "jammed"}, {"Q", 1.5e-6}, {"Q_err", 2e-7}, {"particle_steps", 10}};
  ASSERT_EQ(store.complete(first.job_id, first.token, done.dump()), WriteOutcome::applied);
  const Lease second = *store.claim(worker, 30.0);
  nlohmann::json unstable = nlohmann::json::parse(fake_result("unstable"));
  unstable["unstable"] = {{"quantity", "step_displacement"}, {"step", 120}, {"value", 0.5}};
  ASSERT_EQ(store.complete(second.job_id, second.token, unstable.dump()), WriteOutcome::applied);
  store.claim(worker, 30.0);  // the child's job: running

  rows = store.list_sweep_jobs(parent.sweep_id);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].state, JobState::done);
  EXPECT_EQ(rows[0].status, "jammed");
  EXPECT_EQ(rows[0].Q, std::optional<double>(1.5e-6));
  EXPECT_EQ(rows[0].Q_err, std::optional<double>(2e-7));
  EXPECT_EQ(rows[0].attempts, 1);
  EXPECT_EQ(rows[1].state, JobState::failed);
  EXPECT_EQ(rows[1].status, "unstable");
  EXPECT_EQ(rows[1].unstable_quantity, "step_displacement");
  EXPECT_NE(rows[1].last_error.find("step_displacement = 0.5 beyond the limit"), std::string::npos)
      << rows[1].last_error;
  EXPECT_EQ(rows[2].state, JobState::running);

  const auto failed = store.list_sweep_jobs(parent.sweep_id, {JobState::failed});
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].id, parent.job_ids[1]);
  const auto some = store.list_sweep_jobs(parent.sweep_id, {JobState::running, JobState::done});
  ASSERT_EQ(some.size(), 2u);
  EXPECT_EQ(some[0].id, parent.job_ids[0]);
  EXPECT_EQ(some[1].id, child.job_ids[0]);
  EXPECT_TRUE(store.list_sweep_jobs(parent.sweep_id, {JobState::cancelled}).empty());
}

TEST(JobStore, CancelKeepsJobsOtherSweepsNeedAndStopsRunningOnes) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const SubmitResult a = store.submit_sweep({"a", "{}", 0, 3, {tiny_scene(0.01), tiny_scene(0.02), tiny_scene(0.03)}});
  const SubmitResult b = store.submit_sweep({"b", "{}", 0, 3, {tiny_scene(0.02)}});
  const std::int64_t worker = store.register_worker("host", 1);
  const Lease running = *store.claim(worker, 30.0);  // job of f = 0.01
  ASSERT_EQ(running.job_id, a.job_ids[0]);
  const CancelResult cancel = *store.cancel_sweep(a.sweep_id);
  EXPECT_EQ(cancel.cancelled, 1);  // f = 0.03
  EXPECT_EQ(cancel.stopping, 1);   // f = 0.01, running
  EXPECT_EQ(cancel.kept, 1);       // f = 0.02, needed by b
  EXPECT_EQ(store.get_job(b.job_ids[0])->job.state, JobState::queued);
  EXPECT_EQ(store.heartbeat(running.job_id, running.token, "{}", 30.0), HeartbeatVerdict::cancelled);
  EXPECT_EQ(store.get_job(running.job_id)->job.state, JobState::cancelled);
  EXPECT_TRUE(store.get_sweep(a.sweep_id)->cancelled_at.has_value());
  EXPECT_FALSE(store.cancel_sweep(999).has_value());
  // Resubmitting a cancelled scene queues it again.
  const SubmitResult again = store.submit_sweep({"c", "{}", 0, 3, {tiny_scene(0.03)}});
  EXPECT_EQ(again.reused, 1);
  EXPECT_EQ(store.get_job(again.job_ids[0])->job.state, JobState::queued);
}

TEST(JobStore, PreparationLockIsExclusiveUntilItExpires) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const std::string scene = tiny_scene(0.01);
  const std::string family = family_hash(parse_scene_text(scene));
  const std::int64_t one = store.register_worker("host", 1);
  const std::int64_t two = store.register_worker("host", 2);
  EXPECT_EQ(store.claim_preparation(family, scene, one, 0.2), PreparationClaim::yours);
  EXPECT_EQ(store.claim_preparation(family, scene, two, 0.2), PreparationClaim::busy);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(store.claim_preparation(family, scene, two, 30.0), PreparationClaim::yours);
  EXPECT_FALSE(store.finish_preparation(family, one, "/data/other.ckpt", 1)) << "one lost the lock: fenced";
  EXPECT_TRUE(store.finish_preparation(family, two, "/data/prepared.ckpt", 12345));
  EXPECT_FALSE(store.finish_preparation(family, two, "/data/other.ckpt", 1)) << "a published state is kept";
  EXPECT_EQ(store.get_family(family)->prepared_path, "/data/prepared.ckpt");
  EXPECT_EQ(store.claim_preparation(family, scene, one, 30.0), PreparationClaim::ready);
  EXPECT_EQ(store.get_family(family)->preparation_particle_steps.value_or(0), 12345);
  store.forget_prepared(family);
  EXPECT_EQ(store.claim_preparation(family, scene, one, 30.0), PreparationClaim::yours);
}

// Two done jobs of one family: each result counts the preparation it started from, which was
// computed once; the group's computed particle-steps count it once, the raw sum twice.
TEST(JobStore, ComputedParticleStepsCountAFamilysPreparationOnce) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const std::string first = tiny_scene(0.01), second = tiny_scene(0.02);
  const std::string family = family_hash(parse_scene_text(first));
  ASSERT_EQ(family, family_hash(parse_scene_text(second)));
  const SubmitResult sweep = store.submit_sweep({"family", "{}", 0, 3, {first, second}});
  const std::int64_t worker = store.register_worker("host", 1);
  ASSERT_EQ(store.claim_preparation(family, first, worker, 30.0), PreparationClaim::yours);
  store.finish_preparation(family, worker, "/data/prepared.ckpt", 400);
  for (int k = 0; k < 2; ++k) {
    const std::optional<Lease> lease = store.claim(worker, 30.0);
    ASSERT_TRUE(lease);
    ASSERT_EQ(store.complete(lease->job_id, lease->token, fake_result("flowing")), WriteOutcome::applied);
  }
  EXPECT_EQ(store.get_sweep(sweep.sweep_id)->particle_steps_done, 2000);  // 1000 per result
  EXPECT_EQ(store.computed_particle_steps(sweep.sweep_id), 2 * (1000 - 400) + 400);
  // A family whose preparation was never published counts in full for each job.
  const SubmitResult other = store.submit_sweep({"other", "{}", 0, 3, {tiny_scene(0.01, 2)}});
  const std::optional<Lease> lease = store.claim(worker, 30.0);
  ASSERT_TRUE(lease);
  ASSERT_EQ(store.complete(lease->job_id, lease->token, fake_result("flowing")), WriteOutcome::applied);
  EXPECT_EQ(store.computed_particle_steps(other.sweep_id), 1000);
  EXPECT_EQ(store.computed_particle_steps(99999), 0);
}

// Issue 32, finding 2: what the sweep list and the f_c driver read instead of every sweep once
// per search: the children by the parent index, every group's computed steps in one query, a
// per-sweep last event, and a change stamp that sees this store's and other connections' writes.
TEST(JobStore, ChildSweepsLastEventsAndTheChangeStamp) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const SubmitResult parent =
      store.submit_sweep({"search", R"({"fc_search": {}})", 0, 3, {tiny_scene(0.0, 7), tiny_scene(0.01, 7)}});
  SweepSubmission round{"search/fc_search", "{}", 0, 3, {tiny_scene(0.02, 7)}};
  round.parent_id = parent.sweep_id;
  const SubmitResult first = store.submit_sweep(round);
  round.scenes = {tiny_scene(0.03, 7)};
  const SubmitResult second = store.submit_sweep(round);
  const SubmitResult grid = store.submit_sweep({"grid", "not json", 0, 3, {tiny_scene(0.04, 7)}});
  const auto children = store.list_child_sweeps(parent.sweep_id);
  ASSERT_EQ(children.size(), 2u);
  EXPECT_EQ(children[0].id, second.sweep_id);  // newest first
  EXPECT_EQ(children[1].id, first.sweep_id);
  EXPECT_EQ(children[0].parent_id, std::optional<std::int64_t>(parent.sweep_id));
  EXPECT_FALSE(store.get_sweep(parent.sweep_id)->parent_id);
  EXPECT_FALSE(store.get_sweep(grid.sweep_id)->parent_id);
  EXPECT_TRUE(store.list_child_sweeps(grid.sweep_id).empty());
  const auto steps = store.computed_particle_steps_of_every_sweep();
  for (const auto& sweep : store.list_sweeps()) {
    EXPECT_EQ(steps.at(sweep.id), store.computed_particle_steps(sweep.id)) << sweep.id;
  }

  const std::int64_t before_event = store.get_sweep(first.sweep_id)->last_event_id;
  const std::int64_t parent_event = store.get_sweep(parent.sweep_id)->last_event_id;
  EXPECT_GT(before_event, 0);
  const JobStore::ChangeStamp quiet = store.change_stamp();
  store.list_sweeps();
  EXPECT_EQ(store.change_stamp(), quiet) << "reads change nothing";
  const std::int64_t worker = store.register_worker("host", 1);
  EXPECT_NE(store.change_stamp(), quiet);
  // A claim and a heartbeat of the first child's job: its last event moves on the claim only.
  std::optional<Lease> lease;
  for (int k = 0; k < 5 && !(lease && lease->job_id == first.job_ids[0]); ++k) lease = store.claim(worker, 30.0);
  ASSERT_TRUE(lease && lease->job_id == first.job_ids[0]);
  const std::int64_t claimed_event = store.get_sweep(first.sweep_id)->last_event_id;
  EXPECT_GT(claimed_event, before_event);
  ASSERT_EQ(store.heartbeat(lease->job_id, lease->token, "{}", 30.0), HeartbeatVerdict::proceed);
  EXPECT_EQ(store.get_sweep(first.sweep_id)->last_event_id, claimed_event) << "a heartbeat is no event";
  // Another connection's commit (a worker process on the same file) changes the stamp too.
  const JobStore::ChangeStamp mine = store.change_stamp();
  {
    JobStore other = JobStore::open(dir.file("queue.db"));
    other.register_worker("other host", 2);
  }
  EXPECT_NE(store.change_stamp(), mine);
  (void)parent_event;
}

// Issue 32, finding 4: a multi-chunk submission that fails after its first chunk leaves nothing
// claimable: its jobs are written cancelled and in no sweep until the sweep itself is written.
// The fault is injected by a trigger that refuses the second chunk's first insert.
TEST(JobStore, AFailedBigSubmissionLeavesNoQueuedJobAndNoSweep) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  JobStore store = JobStore::open(path);
  std::vector<std::string> scenes;
  for (std::size_t i = 0; i < JobStore::k_submit_chunk + 10; ++i) scenes.push_back(tiny_scene(1e-5 * (i + 1), 3));
  auto exec_raw = [&](const std::string& sql) {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &raw), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(raw);
    sqlite3_close(raw);
  };
  exec_raw("CREATE TRIGGER fail_second_chunk BEFORE INSERT ON jobs WHEN (SELECT COUNT(*) FROM jobs) >= " +
           std::to_string(JobStore::k_submit_chunk) + " BEGIN SELECT RAISE(ABORT, 'injected fault'); END");
  EXPECT_THROW(store.submit_sweep({"big", "{}", 0, 3, scenes}), StoreError);
  EXPECT_TRUE(store.list_sweeps().empty());
  EXPECT_EQ(store.metrics().jobs.queued, 0) << "jobs of a refused submission are claimable";
  EXPECT_EQ(store.metrics().jobs.total(), 0) << "the first chunk's jobs were not deleted";
  EXPECT_FALSE(store.claim(store.register_worker("host", 1), 30.0));
  exec_raw("DROP TRIGGER fail_second_chunk");
  const SubmitResult again = store.submit_sweep({"big", "{}", 0, 3, scenes});
  EXPECT_EQ(again.jobs, static_cast<std::int64_t>(scenes.size()));
  EXPECT_EQ(again.reused, 0);
  EXPECT_EQ(store.metrics().jobs.queued, static_cast<std::int64_t>(scenes.size()));
  EXPECT_EQ(store.get_sweep(again.sweep_id)->counts.queued, static_cast<std::int64_t>(scenes.size()));
  EXPECT_EQ(store.integrity_check(), "ok");
}

TEST(JobStore, ConcurrentClaimsFromManyConnectionsNeverShareAJob) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  std::vector<std::string> scenes;
  for (int i = 0; i < 100; ++i) scenes.push_back(tiny_scene(0.001 * (i + 1)));
  JobStore::open(path).submit_sweep({"many", "{}", 0, 3, scenes});
  std::vector<std::vector<std::int64_t>> claimed(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      JobStore store = JobStore::open(path);
      const std::int64_t worker = store.register_worker("host", t);
      while (std::optional<Lease> lease = store.claim(worker, 30.0)) {
        claimed[t].push_back(lease->job_id);
        store.complete(lease->job_id, lease->token, fake_result("flowing"));
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  std::vector<std::int64_t> all;
  for (const auto& ids : claimed) all.insert(all.end(), ids.begin(), ids.end());
  std::sort(all.begin(), all.end());
  EXPECT_EQ(all.size(), 100u);
  EXPECT_EQ(std::adjacent_find(all.begin(), all.end()), all.end());
  JobStore store = JobStore::open(path);
  EXPECT_EQ(store.metrics().jobs.done, 100);
  EXPECT_EQ(store.integrity_check(), "ok");
}

}  // namespace
}  // namespace jamflow::store
