// jamflow-worker work against a real SQLite file: many processes, kill -9, SIGTERM, unstable
// runs, stale workers, dedupe and damaged checkpoints.
#include <gtest/gtest.h>

#include <signal.h>

#include <filesystem>
#include <map>
#include <memory>
#include <regex>
#include <set>
#include <sstream>

#include "jamflow/scene.hpp"
#include "jamflow/store/job_store.hpp"
#include "store_test_support.hpp"

namespace jamflow::store {
namespace {

using testing::physics_of;
using testing::Process;
using testing::read_text;
using testing::TempDir;
using testing::tiny_scene;
using testing::wait_until;

// Long enough to be caught in the middle: about 3 s of wall time on this host, at least 240k
// steps of 24 disks (about 15 s at the 4e5 particle-steps/s of a loaded 2-core host; 0.4 s on a
// quiet Zen 5, which is why it is measured); the waits below allow 90 s.
double long_stop_time() { return testing::stop_time_lasting(3.0, 12000.0); }

class WorkerTest : public ::testing::Test {
 protected:
  std::string db() const { return m_dir.file("queue.db"); }
  std::string data() const { return m_dir.file("data"); }
  std::string log() const { return m_dir.file("worker.log"); }
  std::string log_text() const { return read_text(log()); }

  std::unique_ptr<Process> start_worker(int procs, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"work",           "--db", db(), "--data", data(), "--procs", std::to_string(procs),
                                     "--poll-seconds", "0.05"};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<Process>(args, log());
  }

  // `jamflow-worker run` on the scene: the uninterrupted reference result.
  std::unique_ptr<Process> start_reference(const std::string& scene, const std::string& name) {
    testing::write_text(m_dir.file(name + ".json"), scene);
    return std::make_unique<Process>(
        std::vector<std::string>{"run", m_dir.file(name + ".json"), "--out", m_dir.file(name + ".result.json")},
        m_dir.file(name + ".log"));
  }
  nlohmann::json reference_result(Process& process, const std::string& name) {
    EXPECT_TRUE(process.exited_cleanly(60.0)) << read_text(m_dir.file(name + ".log"));
    return physics_of(read_text(m_dir.file(name + ".result.json")));
  }

  std::string checkpoint_of(const JobInfo& job) const { return data() + "/" + job.hash + ".ckpt"; }

  static bool has_event(const JobDetail& detail, const std::string& text) {
    for (const JobEvent& event : detail.events) {
      if (event.reason.find(text) != std::string::npos) return true;
    }
    return false;
  }
  static int count_to(const JobDetail& detail, const std::string& state) {
    int count = 0;
    for (const JobEvent& event : detail.events) count += event.to_state == state ? 1 : 0;
    return count;
  }
  static std::string events_text(const JobDetail& detail) {
    std::string out;
    for (const JobEvent& event : detail.events) {
      out += event.from_state + " -> " + event.to_state + ": " + event.reason + " (worker " + event.worker + ")\n";
    }
    return out;
  }

  static std::optional<pid_t> owner_pid(JobStore& store, const JobInfo& job) {
    for (const WorkerInfo& worker : store.list_workers()) {
      if (std::to_string(worker.id) == job.owner) return static_cast<pid_t>(worker.pid);
    }
    return std::nullopt;
  }

  TempDir m_dir;
};

// Four worker processes drain 200 queued jobs: every job runs exactly once, none is lost.
TEST_F(WorkerTest, FourProcessesRunTwoHundredJobsEachExactlyOnce) {
  std::vector<std::string> scenes;
  for (int i = 0; i < 200; ++i) scenes.push_back(tiny_scene(0.0005 * (i + 1), 1 + i % 4));
  JobStore store = JobStore::open(db());
  const SubmitResult sweep = store.submit_sweep({"two hundred", "{}", 0, 3, scenes});
  ASSERT_EQ(sweep.jobs, 200);

  std::unique_ptr<Process> worker = start_worker(4, {"--idle-exit", "--lease-seconds", "30"});
  ASSERT_TRUE(worker->exited_cleanly(50.0)) << log_text();

  const SweepInfo info = *store.get_sweep(sweep.sweep_id);
  EXPECT_EQ(info.counts.done, 200) << log_text();
  EXPECT_EQ(info.counts.total(), 200);
  std::set<std::string> claimers;
  for (const JobInfo& job : store.sweep_jobs(sweep.sweep_id)) {
    const JobDetail detail = *store.get_job(job.id);
    EXPECT_EQ(job.state, JobState::done);
    EXPECT_EQ(job.attempts, 1) << events_text(detail);
    EXPECT_EQ(count_to(detail, "running"), 1) << events_text(detail);
    EXPECT_EQ(count_to(detail, "done"), 1) << events_text(detail);
    EXPECT_FALSE(job.result_json.empty());
    for (const JobEvent& event : detail.events) {
      if (event.to_state == "running") claimers.insert(event.worker);
    }
  }
  EXPECT_EQ(claimers.size(), 4u) << "every worker process should have taken jobs";
  EXPECT_EQ(store.integrity_check(), "ok");
  // Four families (seeds 1..4), each prepared once, with its Pi(phi0) recorded.
  const std::vector<FamilyInfo> families = store.list_families();
  ASSERT_EQ(families.size(), 4u);
  for (const FamilyInfo& family : families) {
    EXPECT_FALSE(family.prepared_path.empty());
    EXPECT_GT(family.relaxed_plate_pressure.value_or(0.0), 0.0);
    EXPECT_GT(family.preparation_particle_steps.value_or(0), 0);
  }
  EXPECT_NE(log_text().find("prepared family"), std::string::npos);
  const Metrics metrics = store.metrics();
  EXPECT_EQ(metrics.jobs.done, 200);
  EXPECT_EQ(metrics.workers_alive, 0);  // all stopped
  EXPECT_EQ(metrics.families_prepared, 4);
}

// kill -9 of a worker mid-job: the job returns when its lease expires and resumes from its
// checkpoint to a result bit-identical to an uninterrupted run.
TEST_F(WorkerTest, KillNineMidJobResumesFromCheckpointBitIdentical) {
  const std::string scene = tiny_scene(0.01, 7, long_stop_time());
  std::unique_ptr<Process> reference = start_reference(scene, "reference");
  JobStore store = JobStore::open(db());
  const std::int64_t job_id = store.submit_sweep({"kill", "{}", 0, 3, {scene}}).job_ids[0];
  std::unique_ptr<Process> worker =
      start_worker(2, {"--idle-exit", "--lease-seconds", "1.5", "--checkpoint-every", "0.3"});

  const std::string checkpoint = checkpoint_of(store.get_job(job_id)->job);
  ASSERT_TRUE(wait_until(
      [&] {
        const JobInfo job = store.get_job(job_id)->job;
        return job.state == JobState::running && std::filesystem::exists(checkpoint) &&
               nlohmann::json::parse(job.progress_json).value("production_time", 0.0) > 0.0;
      },
      20.0))
      << log_text();
  const JobInfo running = store.get_job(job_id)->job;
  const std::optional<pid_t> victim = owner_pid(store, running);
  ASSERT_TRUE(victim);
  ASSERT_EQ(::kill(*victim, SIGKILL), 0);

  ASSERT_TRUE(wait_until([&] { return store.get_job(job_id)->job.state == JobState::done; }, 90.0)) << log_text();
  const JobDetail detail = *store.get_job(job_id);
  EXPECT_EQ(detail.job.attempts, 2) << events_text(detail);
  EXPECT_TRUE(has_event(detail, "expired")) << events_text(detail);
  EXPECT_TRUE(has_event(detail, "resumed from checkpoint at produce")) << events_text(detail);
  EXPECT_NE(detail.events.back().worker, running.owner) << "another worker should finish it";
  EXPECT_NE(log_text().find("killed by signal 9"), std::string::npos) << log_text();
  EXPECT_EQ(physics_of(detail.job.result_json), reference_result(*reference, "reference"));
  EXPECT_TRUE(worker->exited_cleanly(20.0)) << log_text();
  EXPECT_FALSE(std::filesystem::exists(checkpoint)) << "a done job's checkpoint is removed";
}

// Core lending: the only running job of a two-process worker borrows the idle sibling's core
// (two kernel threads) and hands it back when the sibling claims a job; the results are those of
// one-thread standalone runs, bit for bit.
TEST_F(WorkerTest, ARunningJobBorrowsTheIdleSiblingsCoreAndHandsItBack) {
  // Sized for two threads, on which it runs from the start: 300000 steps. A second thread on
  // 24 disks only adds barrier waits, 3 us a step on a quiet host and up to 200 us on a loaded
  // one, so this lasts about 1 s to 60 s: long enough to be caught running, short enough to end
  // within the wait below. The one-thread rate (long_stop_time) is 30 to 100 times faster here,
  // so a length from it could not end in time.
  const std::string first_scene = tiny_scene(0.01, 21, 15000.0);
  const std::string second_scene = tiny_scene(0.01, 22, 200.0);
  std::unique_ptr<Process> first_reference = start_reference(first_scene, "first");
  std::unique_ptr<Process> second_reference = start_reference(second_scene, "second");
  JobStore store = JobStore::open(db());
  const std::int64_t first = store.submit_sweep({"lend", "{}", 0, 3, {first_scene}}).job_ids[0];
  // 24 disks: far below the default size from which lending pays, so the test lowers it.
  std::unique_ptr<Process> worker = start_worker(2, {"--idle-exit", "--lend-min-disks", "1"});
  const std::regex borrowed("job=" + std::to_string(first) + " hash=[0-9a-f]+: 2 threads on 2 cores");
  ASSERT_TRUE(wait_until([&] { return std::regex_search(log_text(), borrowed); }, 30.0)) << log_text();
  const std::int64_t second = store.submit_sweep({"lend-2", "{}", 0, 3, {second_scene}}).job_ids[0];
  ASSERT_TRUE(wait_until([&] { return store.get_job(second)->job.state == JobState::done; }, 60.0)) << log_text();
  ASSERT_TRUE(wait_until([&] { return store.get_job(first)->job.state == JobState::done; }, 90.0)) << log_text();
  ASSERT_TRUE(worker->exited_cleanly(20.0)) << log_text();
  // The first job went back to one thread for the second (whose claim line comes once its core
  // is back), before it ended.
  const std::string text = log_text();
  std::smatch lent, returned;
  ASSERT_TRUE(std::regex_search(text, lent, borrowed)) << text;
  const std::string after = text.substr(static_cast<std::size_t>(lent.position(0)));
  ASSERT_TRUE(std::regex_search(after, returned,
                                std::regex("job=" + std::to_string(first) + " hash=[0-9a-f]+: 1 thread on 1 core")))
      << text;
  const std::size_t first_done = after.find("done job=" + std::to_string(first));
  ASSERT_NE(first_done, std::string::npos) << text;
  EXPECT_LT(static_cast<std::size_t>(returned.position(0)), first_done) << text;
  EXPECT_LT(after.find("claim job=" + std::to_string(second)), first_done) << text;
  EXPECT_EQ(physics_of(store.get_job(first)->job.result_json), reference_result(*first_reference, "first"));
  EXPECT_EQ(physics_of(store.get_job(second)->job.result_json), reference_result(*second_reference, "second"));
}

// SIGTERM: the worker checkpoints and releases its job at once, without spending an attempt.
TEST_F(WorkerTest, SigtermReleasesAtOnceWithoutCountingAnAttempt) {
  const std::string scene = tiny_scene(0.01, 8, long_stop_time());
  std::unique_ptr<Process> reference = start_reference(scene, "reference");
  JobStore store = JobStore::open(db());
  const std::int64_t job_id = store.submit_sweep({"term", "{}", 0, 3, {scene}}).job_ids[0];
  std::unique_ptr<Process> worker = start_worker(1, {"--lease-seconds", "2"});
  ASSERT_TRUE(wait_until(
      [&] {
        const JobInfo job = store.get_job(job_id)->job;
        return job.state == JobState::running && nlohmann::json::parse(job.progress_json).value("steps", 0) > 0;
      },
      20.0))
      << log_text();

  const auto signalled = std::chrono::steady_clock::now();
  worker->signal(SIGTERM);
  ASSERT_TRUE(worker->exited_cleanly(5.0)) << log_text();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count(), 5.0);
  const JobDetail released = *store.get_job(job_id);
  EXPECT_EQ(released.job.state, JobState::queued) << events_text(released);
  EXPECT_EQ(released.job.attempts, 0);
  EXPECT_TRUE(has_event(released, "released, attempt not counted")) << events_text(released);
  EXPECT_TRUE(std::filesystem::exists(checkpoint_of(released.job)));

  std::unique_ptr<Process> again = start_worker(1, {"--idle-exit", "--lease-seconds", "2", "--log-every", "0.5"});
  ASSERT_TRUE(again->exited_cleanly(90.0)) << log_text();
  const JobDetail done = *store.get_job(job_id);
  EXPECT_EQ(done.job.state, JobState::done) << events_text(done);
  EXPECT_EQ(done.job.attempts, 1);
  EXPECT_TRUE(has_event(done, "resumed from checkpoint")) << events_text(done);
  EXPECT_EQ(physics_of(done.job.result_json), reference_result(*reference, "reference"));

  // The log an operator reads: every line has an ISO UTC timestamp and a level; the job's
  // lines carry its id; while it runs, a progress line comes every --log-every seconds.
  const std::regex line_format(R"(^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z (INFO|WARN|ERROR) .+)");
  const std::string job_word = "job=" + std::to_string(job_id) + " ";
  const std::regex progress_format(
      R"(progress: phase=produce t=[0-9.]+ production=[0-9.]+/[0-9.e+]+ Q=\S+ Q_estimate=\S+ drift=\S+ steps=\d+ rate=\S+)");
  std::istringstream lines(log_text());
  int progress_lines = 0, lines_with_the_job = 0;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_TRUE(std::regex_match(line, line_format)) << line;
    if (line.find(job_word) == std::string::npos) continue;
    ++lines_with_the_job;
    if (std::regex_search(line, progress_format)) ++progress_lines;
  }
  EXPECT_GE(lines_with_the_job, 4) << log_text();  // claim, resume, progress..., done
  EXPECT_GE(progress_lines, 1) << log_text();
}

// An unstable job fails after one attempt (deterministic, not retried); the others complete.
TEST_F(WorkerTest, UnstableJobFailsAfterOneAttemptAndTheRestComplete) {
  std::vector<std::string> scenes = {testing::unstable_scene()};
  for (int i = 0; i < 5; ++i) scenes.push_back(tiny_scene(0.002 * (i + 1)));
  JobStore store = JobStore::open(db());
  const SubmitResult sweep = store.submit_sweep({"unstable", "{}", 0, 3, scenes});
  std::unique_ptr<Process> worker = start_worker(2, {"--idle-exit"});
  ASSERT_TRUE(worker->exited_cleanly(30.0)) << log_text();

  const JobDetail unstable = *store.get_job(sweep.job_ids[0]);
  EXPECT_EQ(unstable.job.state, JobState::failed) << events_text(unstable);
  EXPECT_EQ(unstable.job.attempts, 1);
  EXPECT_EQ(count_to(unstable, "running"), 1);
  EXPECT_NE(unstable.job.last_error.find("unstable"), std::string::npos) << unstable.job.last_error;
  EXPECT_NE(unstable.job.last_error.find("beyond the limit"), std::string::npos) << unstable.job.last_error;
  EXPECT_EQ(nlohmann::json::parse(unstable.job.result_json)["status"], "unstable");
  const SweepInfo info = *store.get_sweep(sweep.sweep_id);
  EXPECT_EQ(info.counts.done, 5);
  EXPECT_EQ(info.counts.failed, 1);
  EXPECT_NE(log_text().find("unstable, not retried"), std::string::npos);
}

// A stale worker, with processes: a worker frozen past its lease (SIGSTOP) is taken over; when it
// wakes up its heartbeat finds the lease lost and it writes nothing.
TEST_F(WorkerTest, StaleWorkerProcessCannotWriteItsResult) {
  const std::string scene = tiny_scene(0.01, 9, long_stop_time());
  std::unique_ptr<Process> reference = start_reference(scene, "reference");
  JobStore store = JobStore::open(db());
  const std::int64_t job_id = store.submit_sweep({"stale", "{}", 0, 3, {scene}}).job_ids[0];
  std::unique_ptr<Process> stale = start_worker(1, {"--lease-seconds", "1", "--checkpoint-every", "0.2"});
  ASSERT_TRUE(wait_until(
      [&] {
        const JobInfo job = store.get_job(job_id)->job;
        return job.state == JobState::running && nlohmann::json::parse(job.progress_json).value("steps", 0) > 0;
      },
      20.0))
      << log_text();
  const JobInfo first = store.get_job(job_id)->job;
  const pid_t frozen = *owner_pid(store, first);
  // Freeze it just after a heartbeat committed, so it holds no SQLite lock while stopped.
  ASSERT_TRUE(wait_until([&] { return store.get_job(job_id)->job.updated_at != first.updated_at; }, 5.0));
  ASSERT_EQ(::kill(frozen, SIGSTOP), 0);

  std::unique_ptr<Process> fresh = start_worker(1, {"--idle-exit", "--lease-seconds", "5"});
  ASSERT_TRUE(fresh->exited_cleanly(90.0)) << log_text();
  const JobDetail taken = *store.get_job(job_id);
  ASSERT_EQ(taken.job.state, JobState::done) << events_text(taken);
  ASSERT_EQ(::kill(frozen, SIGCONT), 0);
  ASSERT_TRUE(wait_until([&] { return log_text().find("lease lost") != std::string::npos; }, 10.0)) << log_text();
  stale->signal(SIGTERM);
  EXPECT_TRUE(stale->exited_cleanly(10.0)) << log_text();

  const JobDetail detail = *store.get_job(job_id);
  EXPECT_EQ(count_to(detail, "done"), 1) << events_text(detail);
  EXPECT_EQ(detail.job.attempts, 2);
  EXPECT_EQ(detail.job.result_json, taken.job.result_json) << "the stale worker overwrote the result";
  EXPECT_EQ(physics_of(detail.job.result_json), reference_result(*reference, "reference"));
}

// One scene submitted twice in one sweep and again in a second sweep is one job, run once.
TEST_F(WorkerTest, SameSceneSubmittedTwiceAndInTwoSweepsRunsOnce) {
  JobStore store = JobStore::open(db());
  const std::string scene = tiny_scene(0.01, 3);
  nlohmann::json spelled_out = nlohmann::json::parse(scene);  // same scene, defaults written out
  spelled_out["size_ratio"] = 1.4;
  spelled_out["dt"] = 0.05;
  const SubmitResult first = store.submit_sweep({"first", "{}", 0, 3, {scene, scene, tiny_scene(0.02, 3)}});
  const SubmitResult second = store.submit_sweep({"second", "{}", 0, 3, {spelled_out.dump(), tiny_scene(0.03, 3)}});
  EXPECT_EQ(first.jobs, 2);
  EXPECT_EQ(second.reused, 1);
  ASSERT_EQ(second.job_ids[0], first.job_ids[0]);
  EXPECT_EQ(store.metrics().jobs.queued, 3);

  std::unique_ptr<Process> worker = start_worker(2, {"--idle-exit"});
  ASSERT_TRUE(worker->exited_cleanly(30.0)) << log_text();
  const JobDetail shared = *store.get_job(first.job_ids[0]);
  EXPECT_EQ(count_to(shared, "running"), 1) << events_text(shared);
  EXPECT_EQ(shared.sweep_ids, (std::vector<std::int64_t>{first.sweep_id, second.sweep_id}));
  EXPECT_EQ(store.get_sweep(first.sweep_id)->counts.done, 2);
  EXPECT_EQ(store.get_sweep(second.sweep_id)->counts.done, 2);

  // Submitted again once done: answered from the stored result, nothing queued.
  const SubmitResult third = store.submit_sweep({"third", "{}", 0, 3, {scene}});
  EXPECT_EQ(third.reused, 1);
  EXPECT_EQ(store.get_sweep(third.sweep_id)->counts.done, 1);
  EXPECT_EQ(store.metrics().jobs.queued, 0);
  EXPECT_EQ(count_to(*store.get_job(first.job_ids[0]), "running"), 1);
}

// A damaged job checkpoint, and a damaged prepared state: detected, and the job still completes.
TEST_F(WorkerTest, DamagedCheckpointIsDetectedAndTheJobStillCompletes) {
  const std::string scene = tiny_scene(0.01, 5);
  std::unique_ptr<Process> reference = start_reference(scene, "reference");
  JobStore store = JobStore::open(db());
  const std::int64_t job_id = store.submit_sweep({"damaged", "{}", 0, 3, {scene}}).job_ids[0];
  std::filesystem::create_directories(data());
  testing::write_text(checkpoint_of(store.get_job(job_id)->job), "JFCKPT01 this is not a checkpoint");
  std::unique_ptr<Process> worker = start_worker(1, {"--idle-exit"});
  ASSERT_TRUE(worker->exited_cleanly(30.0)) << log_text();
  const JobDetail detail = *store.get_job(job_id);
  EXPECT_EQ(detail.job.state, JobState::done) << events_text(detail);
  EXPECT_TRUE(has_event(detail, "damaged checkpoint, restarting from scratch")) << events_text(detail);
  EXPECT_EQ(physics_of(detail.job.result_json), reference_result(*reference, "reference"));

  // The family's prepared state damaged: detected, prepared again, the next job completes.
  const FamilyInfo family = *store.get_family(detail.job.family_hash);
  ASSERT_FALSE(family.prepared_path.empty());
  std::string bytes = read_text(family.prepared_path);
  bytes[bytes.size() / 2] ^= 0x5a;
  testing::write_text(family.prepared_path, bytes);
  const std::int64_t next = store.submit_sweep({"next", "{}", 0, 3, {tiny_scene(0.02, 5)}}).job_ids[0];
  std::unique_ptr<Process> second = start_worker(1, {"--idle-exit"});
  ASSERT_TRUE(second->exited_cleanly(30.0)) << log_text();
  const JobDetail next_detail = *store.get_job(next);
  EXPECT_EQ(next_detail.job.state, JobState::done) << events_text(next_detail);
  EXPECT_TRUE(has_event(next_detail, "unusable, preparing again")) << events_text(next_detail);
}

// Cancelling a sweep stops its running job at the next heartbeat.
TEST_F(WorkerTest, CancelStopsARunningJobAtItsNextHeartbeat) {
  JobStore store = JobStore::open(db());
  const SubmitResult sweep = store.submit_sweep({"cancel", "{}", 0, 3, {tiny_scene(0.01, 11, long_stop_time())}});
  std::unique_ptr<Process> worker = start_worker(1, {"--idle-exit", "--lease-seconds", "1"});
  ASSERT_TRUE(wait_until([&] { return store.get_job(sweep.job_ids[0])->job.state == JobState::running; }, 20.0));
  EXPECT_EQ(store.cancel_sweep(sweep.sweep_id)->stopping, 1);
  ASSERT_TRUE(worker->exited_cleanly(10.0)) << log_text();
  const JobDetail detail = *store.get_job(sweep.job_ids[0]);
  EXPECT_EQ(detail.job.state, JobState::cancelled) << events_text(detail);
  EXPECT_TRUE(detail.job.result_json.empty());
}

// --max-hours: past the walltime a worker takes no new job and exits cleanly.
TEST_F(WorkerTest, MaxHoursStopsTakingNewJobs) {
  JobStore store = JobStore::open(db());
  const SubmitResult sweep = store.submit_sweep({"walltime", "{}", 0, 3, {tiny_scene(0.01)}});
  std::unique_ptr<Process> worker = start_worker(2, {"--max-hours", "0.0000001"});
  ASSERT_TRUE(worker->exited_cleanly(10.0)) << log_text();
  EXPECT_EQ(store.get_job(sweep.job_ids[0])->job.state, JobState::queued);
  EXPECT_NE(log_text().find("walltime"), std::string::npos) << log_text();
}

// Issue 17, finding 7: with a data folder that could not be written, every job went to failed
// after its 3 attempts in 0.16 s. Here the folder is replaced by a regular file under the
// running worker (a write fails for root too, where chmod would not stop it): the jobs are
// released without spending an attempt, and they complete once the folder is back.
TEST_F(WorkerTest, UnwritableDataFolderReleasesJobsWithoutSpendingAttempts) {
  JobStore store = JobStore::open(db());
  std::unique_ptr<Process> worker = start_worker(1, {"--lease-seconds", "30"});
  ASSERT_TRUE(wait_until([&] { return log_text().find("started") != std::string::npos; }, 20.0)) << log_text();
  std::filesystem::rename(data(), data() + ".away");
  testing::write_text(data(), "a file where the data folder was\n");
  const SubmitResult sweep =
      store.submit_sweep({"environment", "{}", 0, 3, {tiny_scene(0.001, 21), tiny_scene(0.002, 22)}});
  const auto releases = [&] {
    int count = 0;
    for (std::int64_t id : sweep.job_ids) {
      const JobDetail detail = *store.get_job(id);
      for (const JobEvent& event : detail.events) {
        count += event.reason.find("environment fault") != std::string::npos ? 1 : 0;
      }
    }
    return count;
  };
  // A deadline, not a timing: the releases back off, and on a loaded host (a sanitizer build
  // beside the suite) two of them took 30 s.
  ASSERT_TRUE(wait_until([&] { return releases() >= 2; }, 90.0)) << log_text();
  for (std::int64_t id : sweep.job_ids) {
    const JobDetail detail = *store.get_job(id);
    EXPECT_NE(detail.job.state, JobState::failed) << events_text(detail);
    EXPECT_LE(detail.job.attempts, 1) << "an environment fault spent an attempt: " << events_text(detail);
  }
  EXPECT_NE(log_text().find("without spending its attempt"), std::string::npos) << log_text();

  std::filesystem::remove(data());
  std::filesystem::rename(data() + ".away", data());
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(sweep.sweep_id)->counts.done == 2; }, 60.0)) << log_text();
  worker->signal(SIGTERM);
  EXPECT_TRUE(worker->exited_cleanly(10.0)) << log_text();
  for (std::int64_t id : sweep.job_ids) {
    const JobDetail detail = *store.get_job(id);
    EXPECT_EQ(detail.job.attempts, 1) << events_text(detail);
  }
}

// Issue 17, finding 7: one periodic checkpoint that could not be written failed the job
// (three times over) although the run itself could go on. The checkpoint's path is taken by
// a non-empty directory, so every rename onto it fails: the run goes on and completes.
TEST_F(WorkerTest, FailedPeriodicCheckpointIsLoggedAndTheRunGoesOn) {
  JobStore store = JobStore::open(db());
  const std::int64_t job_id = store.submit_sweep({"checkpoint", "{}", 0, 3, {tiny_scene(0.01, 23, 5000.0)}}).job_ids[0];
  const std::string blocked = checkpoint_of(store.get_job(job_id)->job);
  std::filesystem::create_directories(blocked);
  testing::write_text(blocked + "/keep", "the checkpoint path is a directory\n");
  std::unique_ptr<Process> worker = start_worker(1, {"--idle-exit", "--checkpoint-every", "0.05"});
  ASSERT_TRUE(worker->exited_cleanly(60.0)) << log_text();
  const JobDetail detail = *store.get_job(job_id);
  EXPECT_EQ(detail.job.state, JobState::done) << events_text(detail) << log_text();
  EXPECT_EQ(detail.job.attempts, 1) << events_text(detail);
  EXPECT_NE(log_text().find("not written"), std::string::npos) << log_text();
  EXPECT_NE(log_text().find("the run goes on"), std::string::npos) << log_text();
}

// Issue 17, finding 7: the log said "will retry" on a job's last attempt too.
TEST_F(WorkerTest, LastAttemptIsNotLoggedAsRetried) {
  JobStore store = JobStore::open(db());
  // A scene the store accepts but the worker cannot start: its prepared state's path is a
  // non-empty directory, so the preparation's write fails with EISDIR, no environment fault.
  const SubmitResult sweep = store.submit_sweep({"last", "{}", 0, 2, {tiny_scene(0.001, 24)}});
  const JobInfo job = store.get_job(sweep.job_ids[0])->job;
  const std::string prepared = data() + "/prepared-" + job.family_hash + ".ckpt";
  std::filesystem::create_directories(prepared);
  testing::write_text(prepared + "/keep", "the prepared state's path is a directory\n");
  std::unique_ptr<Process> worker = start_worker(1, {"--idle-exit"});
  ASSERT_TRUE(worker->exited_cleanly(30.0)) << log_text();
  const JobDetail detail = *store.get_job(job.id);
  EXPECT_EQ(detail.job.state, JobState::failed) << events_text(detail);
  const std::string text = log_text();
  EXPECT_NE(text.find("attempt 1 of 2, will retry"), std::string::npos) << text;
  EXPECT_NE(text.find("attempt 2 of 2, the last: the job is failed"), std::string::npos) << text;
  EXPECT_EQ(text.find("attempt 2 of 2, will retry"), std::string::npos) << text;
}

}  // namespace
}  // namespace jamflow::store
