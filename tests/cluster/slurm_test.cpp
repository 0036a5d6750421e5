// jamflow pilots under a real one-node SLURM (scripts/slurm-local: munge, slurmctld, slurmd under
// a temporary folder), submitted by `jamflow slurm submit`, leasing a sweep from a real
// jamflow-server over HTTP. Where SLURM cannot run at all (not root, a package missing:
// scripts/slurm-local exits 77) every case skips and says why; a SLURM that should start and
// does not fails. Every slurm and munge command is bounded by `timeout`, so nothing here hangs.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "cluster_test_support.hpp"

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

// The local SLURM, started once for the whole suite and stopped at its end.
class LocalSlurm : public ::testing::Environment {
 public:
  enum class Outcome { started, cannot_run_here, failed };
  void SetUp() override {
    const std::string command = "timeout 60 " + std::string(JAMFLOW_SOURCE_DIR) + "/scripts/slurm-local start " +
                                m_dir.path().string() + " > " + m_dir.file("start.log") + " 2>&1";
    const int status = std::system(command.c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    m_outcome = code == 0 ? Outcome::started : code == k_cannot_run_here ? Outcome::cannot_run_here : Outcome::failed;
    ::setenv("SLURM_CONF", m_dir.file("slurm.conf").c_str(), 1);
  }
  void TearDown() override {
    if (m_outcome == Outcome::cannot_run_here) return;  // nothing was started
    const std::string command = "timeout 60 " + std::string(JAMFLOW_SOURCE_DIR) + "/scripts/slurm-local stop " +
                                m_dir.path().string() + " > /dev/null 2>&1";
    [[maybe_unused]] const int status = std::system(command.c_str());
  }
  Outcome outcome() const { return m_outcome; }
  std::string start_log() const { return read_text(m_dir.file("start.log")); }

 private:
  static constexpr int k_cannot_run_here = 77;  // scripts/slurm-local: not root, or a package missing
  TempDir m_dir;
  Outcome m_outcome = Outcome::failed;
};

LocalSlurm* g_slurm = nullptr;

std::string shell(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return out;
  char buffer[4096];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  ::pclose(pipe);
  return out;
}

class SlurmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (g_slurm->outcome() == LocalSlurm::Outcome::cannot_run_here) {
      GTEST_SKIP() << "SLURM cannot run on this host (scripts/slurm-local start: " << g_slurm->start_log() << ")";
    }
    ASSERT_EQ(g_slurm->outcome(), LocalSlurm::Outcome::started)
        << "the local SLURM did not start (scripts/slurm-local):\n"
        << g_slurm->start_log();
    m_slurm_up = true;
    write_text(token_file(), "slurm-test-token\n");
    std::filesystem::permissions(token_file(),
                                 std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
    ASSERT_TRUE(start_server()) << read_text(m_dir.file("server.log"));
  }
  void TearDown() override {
    if (!m_slurm_up || m_sweep == 0) return;
    shell("timeout 10 scancel --name=" + job_name() + " 2>&1");
    wait_until([&] { return pilots().empty(); }, 20.0);
  }

  std::string db() const { return m_dir.file("jobs.db"); }
  std::string token_file() const { return m_dir.file("token"); }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(m_port); }
  std::string job_name() const { return "jamflow-sweep-" + std::to_string(m_sweep); }

  bool start_server() {
    std::filesystem::remove(m_dir.file("server.log"));
    m_server = std::make_unique<Child>(std::vector<std::string>{JAMFLOW_SERVER_BIN, "--db", db(), "--data",
                                                                m_dir.file("server-data"), "--port",
                                                                std::to_string(m_port), "--token-file", token_file()},
                                       m_dir.file("server.log"));
    const auto port = listening_port(m_dir.file("server.log"), 20.0);
    if (port) m_port = *port;
    return port.has_value();
  }

  // `jamflow slurm submit` of the sweep; returns its output.
  std::string submit_pilots(int nodes, const std::string& worker_options) {
    const std::string command = "timeout 30 " + std::string(JAMFLOW_CLI_BIN) + " --server " + url() + " --token-file " +
                                token_file() + " slurm submit " + std::to_string(m_sweep) + " --nodes " +
                                std::to_string(nodes) + " --time 00:10:00 --signal-seconds 30 --worker " +
                                JAMFLOW_WORKER_BIN + " --dir " + m_dir.file("pilots") + " --worker-options '" +
                                worker_options + "' 2>&1";
    return shell(command);
  }
  // squeue lines of the sweep's pilots: "jobid state".
  std::string pilots() const { return shell("timeout 10 squeue -h --name=" + job_name() + " -o '%i %T' 2>&1"); }
  std::string pilot_logs() const {
    std::string text;
    std::error_code missing;
    for (const auto& file : std::filesystem::directory_iterator(m_dir.file("pilots"), missing)) {
      if (file.path().extension() == ".log") text += "== " + file.path().string() + "\n" + read_text(file.path());
    }
    return text;
  }

  TempDir m_dir;
  bool m_slurm_up = false;
  int m_port = 0;
  std::int64_t m_sweep = 0;
  std::unique_ptr<Child> m_server;
};

TEST_F(SlurmTest, AnArrayOfThreePilotsDrainsASweepEachJobDoneExactlyOnce) {
  JobStore store = JobStore::open(db());
  std::vector<std::string> scenes;
  for (int i = 0; i < 6; ++i) scenes.push_back(tiny_scene(0.002 * (i % 3 + 1), 1 + i / 3));
  m_sweep = store.submit_sweep({"slurm", "{}", 0, 3, scenes}).sweep_id;
  const std::string submitted = submit_pilots(3, "--poll-seconds 0.1");
  ASSERT_NE(submitted.find("submitted pilot array"), std::string::npos) << submitted;
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(m_sweep)->counts.done == 6; }, 90.0)) << pilots() << pilot_logs();
  ASSERT_TRUE(wait_until([&] { return pilots().empty(); }, 30.0)) << "the pilots exit once the queue is empty\n"
                                                                  << pilots();
  EXPECT_EQ(exactly_once_problems(store, m_sweep), "");
  const std::string logs = pilot_logs();
  int pilot_count = 0;
  for (std::size_t at = logs.find("supervisor pid"); at != std::string::npos;
       at = logs.find("supervisor pid", at + 1)) {
    ++pilot_count;
  }
  EXPECT_EQ(pilot_count, 3) << logs;
}

TEST_F(SlurmTest, AScancelledPilotReleasesItsJobAndAnotherPilotResumesItFromItsCheckpoint) {
  JobStore store = JobStore::open(db());
  // About 10 s of simulation on this host as loaded now, and never under 40000 units (20 s here
  // before the kernel ran one thread without a team, 0.6 s after): long enough to be caught
  // mid-run.
  const std::string scene = tiny_scene(0.01, 7, store::testing::stop_time_lasting(10.0, 40000.0));
  const auto sweep = store.submit_sweep({"scancel", "{}", 0, 3, {scene, tiny_scene(0.002, 7)}});
  m_sweep = sweep.sweep_id;
  const std::int64_t long_job = sweep.job_ids[0];
  // A 4 s lease: heartbeats (with progress) every second, so the test sees the run under way.
  ASSERT_NE(submit_pilots(1, "--poll-seconds 0.1 --lease-seconds 4").find("submitted"), std::string::npos);
  ASSERT_TRUE(wait_until(
      [&] {
        const auto job = store.get_job(long_job)->job;
        return job.state == JobState::running &&
               nlohmann::json::parse(job.progress_json).value("production_time", 0.0) > 0.0;
      },
      60.0))
      << pilots() << pilot_logs();
  const std::string first = pilots();
  ASSERT_FALSE(first.empty());
  const std::string first_id = first.substr(0, first.find(' '));
  shell("timeout 10 scancel " + first_id);
  ASSERT_TRUE(wait_until([&] { return store.get_job(long_job)->job.state == JobState::queued; }, 20.0)) << pilot_logs();
  // A second array picks the job up from the checkpoint the first pilot left at SIGTERM.
  // A 4 s lease: heartbeats (with progress) every second, so the test sees the run under way.
  ASSERT_NE(submit_pilots(1, "--poll-seconds 0.1 --lease-seconds 4").find("submitted"), std::string::npos);
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(m_sweep)->counts.done == 2; }, 90.0)) << pilot_logs();
  const auto detail = *store.get_job(long_job);
  std::string history;
  for (const auto& event : detail.events) history += event.to_state + ": " + event.reason + "\n";
  EXPECT_NE(history.find("released, attempt not counted"), std::string::npos) << history;
  EXPECT_NE(history.find("resumed from checkpoint"), std::string::npos) << history;
  EXPECT_EQ(detail.job.attempts, 1) << "a scancel (or walltime) stop is not a failed attempt\n" << history;
  EXPECT_EQ(exactly_once_problems(store, m_sweep), "");
}

TEST_F(SlurmTest, TheServerRestartedMidSweepLosesNothing) {
  JobStore store = JobStore::open(db());
  std::vector<std::string> scenes;
  for (int i = 0; i < 6; ++i) scenes.push_back(tiny_scene(0.002 * (i + 1), 5, 6000.0));
  m_sweep = store.submit_sweep({"restart", "{}", 0, 3, scenes}).sweep_id;
  ASSERT_NE(submit_pilots(2, "--poll-seconds 0.1 --lease-seconds 20").find("submitted"), std::string::npos);
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(m_sweep)->counts.done >= 1; }, 60.0)) << pilot_logs();
  const std::int64_t done_before_restart = store.get_sweep(m_sweep)->counts.done;
  m_server->signal(SIGTERM);
  ASSERT_TRUE(m_server->exited_cleanly(20.0));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(start_server());
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(m_sweep)->counts.done == 6; }, 90.0)) << pilot_logs();
  EXPECT_LT(done_before_restart, 6) << "the restart came after the sweep was drained: it tested nothing";
  EXPECT_EQ(exactly_once_problems(store, m_sweep), "");
}

TEST_F(SlurmTest, TheServerUnreachableForThirtySecondsEveryResultArrivesAfterwards) {
  JobStore store = JobStore::open(db());
  std::vector<std::string> scenes;
  for (int i = 0; i < 4; ++i) scenes.push_back(tiny_scene(0.002 * (i + 1), 9, 4000.0));
  m_sweep = store.submit_sweep({"outage", "{}", 0, 3, scenes}).sweep_id;
  ASSERT_NE(submit_pilots(2, "--poll-seconds 0.1 --lease-seconds 60").find("submitted"), std::string::npos);
  ASSERT_TRUE(
      wait_until([&] { return pilot_logs().find("starts from the prepared state") != std::string::npos; }, 60.0))
      << pilot_logs();
  m_server->signal(SIGKILL);
  m_server->wait(5.0);
  std::this_thread::sleep_for(std::chrono::seconds(30));
  const std::string during = pilot_logs();
  ASSERT_TRUE(start_server());
  ASSERT_TRUE(wait_until([&] { return store.get_sweep(m_sweep)->counts.done == 4; }, 90.0)) << pilot_logs();
  EXPECT_NE(during.find("result kept in"), std::string::npos) << "a result finished during the outage was spooled\n"
                                                              << during;
  EXPECT_EQ(exactly_once_problems(store, m_sweep), "");
}

// The jamflow CLI under test; JAMFLOW_TEST_CLI_EXE=/path/to/jamflow runs the cases below against
// another build (to show that a finding reproduces on an old binary).
std::string cli_exe() {
  const char* other = std::getenv("JAMFLOW_TEST_CLI_EXE");
  return other && *other ? other : JAMFLOW_CLI_BIN;
}

// Single-quoted for sh.
std::string sh_quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Issue 32, finding 13: with the default --worker jamflow-worker not on PATH every pilot exited
// 127 at once, the submit said it succeeded and nothing showed the dead pilots. Now the default
// is the worker beside the CLI, a worker that cannot be found is refused (naming --worker), and
// `jamflow slurm status` lists a pilot that ended with its state, exit code and log tail. The
// --dir holds a blank, '#' and '%' (finding 7: it was unquoted in #SBATCH --output, so the log
// went to the part before the blank).
TEST_F(SlurmTest, AWorkerThatCannotRunIsRefusedAndADeadPilotIsShownWithItsLog) {
  JobStore store = JobStore::open(db());
  m_sweep = store.submit_sweep({"dead pilots", "{}", 0, 3, {tiny_scene(0.002, 3)}}).sweep_id;
  const std::string cli =
      "PATH=/usr/bin:/bin timeout 30 " + cli_exe() + " --server " + url() + " --token-file " + token_file() + " slurm ";
  const std::string array = " --nodes 1 --time 00:10:00 --signal-seconds 30 ";
  const std::string id = std::to_string(m_sweep);
  for (const std::string worker : {"/nonexistent/jamflow-worker", "no-such-jamflow-worker"}) {
    const std::string refused = shell(cli + "submit " + id + array + "--worker " + worker + " --dir " +
                                      m_dir.file("refused") + " 2>&1; echo exit=$?");
    EXPECT_NE(refused.find("--worker " + worker), std::string::npos) << refused;
    EXPECT_NE(refused.find("exit=2"), std::string::npos) << refused;
  }
  EXPECT_EQ(pilots(), "") << "a refused worker submits nothing";
  // The default: the jamflow-worker of the same build tree, though PATH has none.
  const std::string dry = shell(cli + "submit " + id + array + "--dry-run 2>&1");
  const std::string built = std::filesystem::canonical(JAMFLOW_WORKER_BIN).string();
  EXPECT_NE(dry.find("exec '" + built + "' work"), std::string::npos) << dry;

  const std::string dying = m_dir.file("dying-worker");
  write_text(dying, "#!/bin/sh\necho \"worker boom: cannot start ($1)\"\nexit 3\n");
  std::filesystem::permissions(dying, std::filesystem::perms::owner_all);
  const std::string dir = m_dir.file("pilots dir #1 %x");
  const std::string submitted =
      shell(cli + "submit " + id + array + "--worker " + dying + " --dir " + sh_quoted(dir) + " 2>&1");
  ASSERT_NE(submitted.find("submitted pilot array"), std::string::npos) << submitted;
  ASSERT_TRUE(wait_until([&] { return pilots().empty(); }, 30.0)) << pilots();
  std::string log;
  std::error_code missing;
  for (const auto& file : std::filesystem::directory_iterator(dir, missing)) {
    if (file.path().extension() == ".log") log += read_text(file.path());
  }
  EXPECT_NE(log.find("worker boom: cannot start (work)"), std::string::npos)
      << "the pilot's log is in --dir, blank, '#' and '%' included: " << log;
  const std::string status = shell(cli + "status " + id + " --dir " + sh_quoted(dir) + " 2>&1");
  EXPECT_NE(status.find("pilots that ended"), std::string::npos) << status;
  EXPECT_NE(status.find("_0 FAILED exit 3:0"), std::string::npos) << status;
  EXPECT_NE(status.find("| worker boom: cannot start (work)"), std::string::npos) << status;
}

// Issue 32, finding 7: --server (JAMFLOW_SERVER), --partition, --account and --dir went into
// the batch script as they were, so a newline in one started a line of its own; running the
// generated script ran it. Now each is refused with an error naming the option. Needs no SLURM:
// the dry run's script is run with bash.
TEST(SlurmScript, AControlCharacterInAnyValueIsRefusedNamingTheOption) {
  TempDir dir;
  const std::string marker = dir.file("injected");
  const std::string injected = "$(printf 'x\\ntouch " + marker + " #')";  // '#': the rest of the line is a comment
  const std::string array = " slurm submit 1 --nodes 1 --time 00:10:00 --dry-run";
  // (option, command): the value with a newline and a command after it.
  const std::vector<std::pair<std::string, std::string>> cases{
      {"--server (or JAMFLOW_SERVER)", "JAMFLOW_SERVER=\"" + injected + "\" timeout 10 " + cli_exe() + array},
      {"--partition", "timeout 10 " + cli_exe() + array + " --partition \"" + injected + "\""},
      {"--account", "timeout 10 " + cli_exe() + array + " --account \"" + injected + "\""},
      {"--dir", "timeout 10 " + cli_exe() + array + " --dir \"" + injected + "\""},
      {"--worker-options", "timeout 10 " + cli_exe() + array + " --worker-options \"" + injected + "\""},
  };
  for (const auto& [option, command] : cases) {
    const std::string script = dir.file("pilot.sbatch"), err = dir.file("err");
    const std::string code =
        shell("cd " + dir.path().string() + " && " + command + " > " + script + " 2> " + err + "; echo $?");
    // Whatever came out is run as SLURM would run it (its worker is not there: exit 127).
    shell("cd " + dir.path().string() + " && timeout 10 bash " + script + " > /dev/null 2>&1");
    EXPECT_FALSE(std::filesystem::exists(marker)) << option << ": the injected line ran\n" << read_text(script);
    std::filesystem::remove(marker);
    EXPECT_EQ(code, "2\n") << option << read_text(err);
    EXPECT_NE(read_text(err).find(option + " must not contain control characters"), std::string::npos)
        << option << ": " << read_text(err);
  }
}

}  // namespace
}  // namespace jamflow

int main(int argc, char** argv) {
  try {
    ::testing::InitGoogleTest(&argc, argv);
    jamflow::g_slurm = new jamflow::LocalSlurm;
    ::testing::AddGlobalTestEnvironment(jamflow::g_slurm);  // gtest owns it
    return RUN_ALL_TESTS();
  } catch (const std::exception& error) {  // the local Slurm could not be set up
    std::fprintf(stderr, "slurm_test: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "slurm_test: an unknown error\n");
  }
  return 1;
}
