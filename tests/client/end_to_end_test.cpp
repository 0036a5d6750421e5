// The CLI end to end: a real jamflow-server on a free port, real jamflow-worker processes on a
// real SQLite file, a tiny sweep submitted, watched and read back through `jamflow` verbs.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "api_client.hpp"
#include "cli.hpp"

namespace jamflow::client {
namespace {

namespace fs = std::filesystem;

struct Outcome {
  int code = 0;
  std::string out;
  std::string err;
};

Outcome run_cli(const std::string& server, std::vector<std::string> args) {
  args.insert(args.begin(), {"jamflow", "--server", server});
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) argv.push_back(a.data());
  std::ostringstream out;
  std::ostringstream err;
  const int code = run(static_cast<int>(argv.size()), argv.data(), out, err);
  return {code, out.str(), err.str()};
}

// Starts `argv` with stdout and stderr into `log`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// Waits up to `timeout_s` for the process to exit; kills it after that. Returns its exit status.
int reap(pid_t pid, int signal_first, double timeout_s) {
  if (pid <= 0) return -1;
  if (signal_first != 0) ::kill(pid, signal_first);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string check_svg(const fs::path& path) {
  const std::string command = std::string(JAMFLOW_PYTHON3) + " " + JAMFLOW_CHECK_SVG + " " + path.string();
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(command.c_str(), "r"), ::pclose);
  std::string output;
  std::array<char, 512> buffer{};
  while (pipe && std::fgets(buffer.data(), buffer.size(), pipe.get()) != nullptr) output += buffer.data();
  return output;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class EndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(JAMFLOW_SERVER_BIN).empty() || std::string(JAMFLOW_WORKER_BIN).empty()) {
      GTEST_SKIP() << "jamflow-server or jamflow-worker is not part of this build";
    }
    ::unsetenv("JAMFLOW_TOKEN_FILE");  // this server runs without a token
    m_dir = fs::temp_directory_path() / ("jamflow_cli_e2e_" + std::to_string(::getpid()));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
    m_server_pid = spawn(
        {JAMFLOW_SERVER_BIN, "--db", (m_dir / "jobs.db").string(), "--data", (m_dir / "data").string(), "--port", "0"},
        m_dir / "server.log");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    const std::string marker = "listening on ";
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string log = read_file(m_dir / "server.log");
      const auto at = log.find(marker);
      if (at != std::string::npos && log.find('\n', at) != std::string::npos) {
        m_url = log.substr(at + marker.size(), log.find('\n', at) - at - marker.size());
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_FALSE(m_url.empty()) << "the server did not start: " << read_file(m_dir / "server.log");
  }

  void TearDown() override {
    reap(m_worker_pid, SIGTERM, 30);
    if (m_server_pid > 0) {
      EXPECT_EQ(reap(m_server_pid, SIGTERM, 30), 0) << read_file(m_dir / "server.log");
    }
    if (!m_dir.empty() && !HasFailure()) fs::remove_all(m_dir);
  }

  void start_workers() {
    m_worker_pid = spawn({JAMFLOW_WORKER_BIN, "work", "--db", (m_dir / "jobs.db").string(), "--data",
                          (m_dir / "data").string(), "--procs", "2", "--idle-exit"},
                         m_dir / "worker.log");
  }

  // Submits an fc_search from the CLI (`submit` with these arguments), runs it on two worker
  // processes and watches it to its end; returns the sweep id ("" after a failed assertion).
  std::string search_to_the_end(const std::vector<std::string>& submit_arguments) {
    std::vector<std::string> arguments{"submit"};
    arguments.insert(arguments.end(), submit_arguments.begin(), submit_arguments.end());
    const auto submitted = run_cli(m_url, arguments);
    EXPECT_EQ(submitted.code, 0) << submitted.err;
    if (submitted.code != 0) return "";
    const std::string id = submitted.out.substr(0, submitted.out.find('\n'));
    // No --idle-exit: between two rounds of a search the queue is empty for a moment.
    m_worker_pid = spawn({JAMFLOW_WORKER_BIN, "work", "--db", (m_dir / "jobs.db").string(), "--data",
                          (m_dir / "data").string(), "--procs", "2", "--poll-seconds", "0.2"},
                         m_dir / "worker.log");
    const auto watched = run_cli(m_url, {"watch", id, "--interval", "0.2"});
    EXPECT_EQ(watched.code, 0) << watched.out << watched.err << read_file(m_dir / "worker.log");
    return watched.code == 0 ? id : "";
  }

  fs::path m_dir;
  std::string m_url;
  pid_t m_server_pid = -1;
  pid_t m_worker_pid = -1;
};

TEST_F(EndToEnd, TinySweepFromSubmitToPlots) {
  const std::vector<std::string> sweep = {"submit", "--name", "e2e",          "--phi0",      "0.85,0.87",
                                          "--H",    "10",     "--f",          "0,1e-4,3e-3", "--set",
                                          "L=20",   "--set",  "prep_time=50", "--set",       "max_time=2000"};
  const auto submitted = run_cli(m_url, sweep);
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string id = submitted.out.substr(0, submitted.out.find('\n'));
  ASSERT_FALSE(id.empty());
  EXPECT_NE(submitted.err.find("6 jobs"), std::string::npos) << submitted.err;

  start_workers();
  const auto watched = run_cli(m_url, {"watch", id, "--interval", "0.2"});
  EXPECT_EQ(watched.code, 0) << watched.out << watched.err << read_file(m_dir / "worker.log");
  EXPECT_EQ(watched.out.find('\x1b'), std::string::npos) << "control codes in a non-terminal";
  EXPECT_EQ(watched.out.find('\r'), std::string::npos);
  EXPECT_NE(watched.out.find("sweep " + id + " ended: 6 done, 0 failed, 0 cancelled"), std::string::npos)
      << watched.out;

  // The flux as CSV: a header and one line per f > 0 point, 2 phi0 x 2 forces.
  const auto flux = run_cli(m_url, {"flux", id, "--csv"});
  ASSERT_EQ(flux.code, 0) << flux.err;
  const auto flux_lines = lines_of(flux.out);
  ASSERT_EQ(flux_lines.size(), 5U) << flux.out;
  EXPECT_EQ(flux_lines[0].rfind("phi0,H,f,Q,Q_err,status", 0), 0U) << flux_lines[0];
  EXPECT_EQ(flux_lines[1].rfind("0.85,10,0.0001,", 0), 0U) << flux_lines[1];
  EXPECT_EQ(flux_lines[4].rfind("0.87,10,0.003,", 0), 0U) << flux_lines[4];

  // f_c per (phi0, H) as an aligned table: title, header, rule, two rows.
  const auto fc = run_cli(m_url, {"fc", id, "--table", "f_c per"});
  ASSERT_EQ(fc.code, 0) << fc.err;
  EXPECT_NE(fc.out.find("phi0   H  state"), std::string::npos) << fc.out;
  EXPECT_NE(fc.out.find("\n0.85  10  "), std::string::npos) << fc.out;
  EXPECT_NE(fc.out.find("\n0.87  10  "), std::string::npos) << fc.out;

  const auto pressure = run_cli(m_url, {"pressure", id, "--csv", "--table", "plate pressure"});
  ASSERT_EQ(pressure.code, 0) << pressure.err;
  const auto pressure_lines = lines_of(pressure.out);
  ASSERT_EQ(pressure_lines.size(), 3U) << pressure.out;
  EXPECT_EQ(pressure_lines[0].rfind("H,phi0,", 0), 0U) << pressure_lines[0];
  EXPECT_NE(pressure_lines[0].find(",P,P_err,"), std::string::npos) << pressure_lines[0];

  const auto collapse = run_cli(m_url, {"collapse", id, "--phi-c", "0.8", "--csv"});
  ASSERT_EQ(collapse.code, 0) << collapse.err;
  EXPECT_NE(collapse.out.find("# f_c scaling (Eq:scaling_fc)"), std::string::npos) << collapse.out;
  EXPECT_NE(collapse.out.find("# flux scaling (Eq:scaling)"), std::string::npos) << collapse.out;
  EXPECT_NE(collapse.out.find("\nphi0,"), std::string::npos) << collapse.out;
  EXPECT_NE(collapse.out.find(",x,y"), std::string::npos) << collapse.out;

  const auto jobs = run_cli(m_url, {"jobs", id, "--csv"});
  ASSERT_EQ(jobs.code, 0) << jobs.err;
  EXPECT_EQ(lines_of(jobs.out).size(), 7U) << jobs.out;

  const fs::path svg = m_dir / "flux.svg";
  const auto plotted = run_cli(m_url, {"plot", id, "flux", "-o", svg.string()});
  ASSERT_EQ(plotted.code, 0) << plotted.err;
  EXPECT_EQ(check_svg(svg).rfind("series=2 legend=2 ", 0), 0U) << check_svg(svg);
  const fs::path profile = m_dir / "profile.svg";
  ASSERT_EQ(run_cli(m_url, {"plot", id, "profile", "-o", profile.string()}).code, 0);
  EXPECT_EQ(check_svg(profile).rfind("series=4 legend=4 ", 0), 0U) << check_svg(profile);

  // The same sweep again is answered from the store: every job reused, nothing to run.
  std::vector<std::string> again = sweep;
  again.emplace_back("--json");
  const auto resubmitted = run_cli(m_url, again);
  ASSERT_EQ(resubmitted.code, 0) << resubmitted.err;
  const auto answer = nlohmann::json::parse(resubmitted.out);
  EXPECT_EQ(answer["jobs"], 6);
  EXPECT_EQ(answer["reused"], 6);
  const auto status = run_cli(m_url, {"status", answer["id"].dump(), "--csv"});
  ASSERT_EQ(status.code, 0) << status.err;
  EXPECT_NE(status.out.find(",6,0,0,6,0,0,1,"), std::string::npos) << status.out;

  // Errors from the real server: one line and the refused exit status.
  const auto missing = run_cli(m_url, {"flux", "999"});
  EXPECT_EQ(missing.code, k_exit_refused);
  EXPECT_EQ(missing.out, "");
  EXPECT_EQ(lines_of(missing.err).size(), 1U) << missing.err;
  const auto bad = run_cli(m_url, {"submit", "--phi0", "1.2", "--H", "10", "--f", "0"});
  EXPECT_EQ(bad.code, k_exit_refused);
  EXPECT_NE(bad.err.find("phi0"), std::string::npos) << bad.err;
  EXPECT_EQ(lines_of(bad.err).size(), 1U) << bad.err;

  const auto cancelled = run_cli(m_url, {"cancel", id});
  EXPECT_EQ(cancelled.code, 0) << cancelled.err;
  EXPECT_EQ(cancelled.out.rfind("sweep " + id + ": 0 queued job(s) cancelled", 0), 0U) << cancelled.out;
}

// The default search (f50) from the CLI on real workers: `jamflow fc` says f_c with its 95 %
// interval, runs and seeds in one sentence per series, the numbers /fc has.
TEST_F(EndToEnd, FcSearchF50SaysFcWithItsIntervalRunsAndSeeds) {
  const std::string id = search_to_the_end({"--name", "e2e f50", "--phi0", "0.88", "--H", "10", "--set", "L=20",
                                            "--set", "prep_time=20", "--fc-search", "--ci", "0.3"});
  ASSERT_FALSE(id.empty());
  const auto answer = run_cli(m_url, {"fc", id, "--json"});
  ASSERT_EQ(answer.code, 0) << answer.err;
  const auto search = nlohmann::json::parse(answer.out).at("search");
  ASSERT_EQ(search.at("method"), "f50") << search.dump(2);
  ASSERT_NE(search.at("state"), "running") << search.dump(2);
  const auto& s = search.at("series").at(0);
  ASSERT_TRUE(s.at("f_c").is_number()) << s.dump(2);
  const auto human = run_cli(m_url, {"fc", id});
  ASSERT_EQ(human.code, 0) << human.err;
  char expected[200];
  std::snprintf(expected, sizeof expected, "f_c = %.3g (95 %%: %.3g to %.3g, %d runs over %d seeds)",
                s.at("f_c").get<double>(), s.at("ci_low").get<double>(), s.at("ci_high").get<double>(),
                s.at("runs").get<int>(), s.at("seeds").get<int>());
  std::string line;
  for (const auto& l : lines_of(human.out)) {
    if (l.starts_with("phi0 0.88, H 10:")) line = l;
  }
  EXPECT_NE(line.find(expected), std::string::npos) << "expected '" << expected << "' in:\n" << human.out;
  // Every run on a seed of its own.
  std::set<std::uint64_t> seeds;
  for (const auto& run : s.at("samples")) seeds.insert(run.at("seed").get<std::uint64_t>());
  EXPECT_EQ(seeds.size(), s.at("samples").size());
  EXPECT_GE(s.at("runs").get<int>(), 2);
  // The search's table as CSV: the estimate's columns, the numbers of the JSON.
  const auto table = run_cli(m_url, {"fc", id, "--csv", "--table", "f_c search"});
  ASSERT_EQ(table.code, 0) << table.err;
  const auto rows = lines_of(table.out);
  ASSERT_GE(rows.size(), 2U) << table.out;
  EXPECT_EQ(rows[0], "phi0,H,state,f_c,ci_low,ci_high,w,runs,seeds,jobs,reason") << table.out;
  std::vector<std::string> cells;
  std::istringstream row(rows[1]);
  for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
  ASSERT_GE(cells.size(), 10U) << rows[1];
  EXPECT_EQ(cells[2], s.at("state").get<std::string>());
  const auto near = [](const std::string& text, double value) {
    return std::abs(std::stod(text) / value - 1.0) < 1e-5;
  };
  EXPECT_TRUE(near(cells[3], s.at("f_c"))) << rows[1];
  EXPECT_TRUE(near(cells[4], s.at("ci_low"))) << rows[1];
  EXPECT_TRUE(near(cells[5], s.at("ci_high"))) << rows[1];
  EXPECT_EQ(std::stoi(cells[7]), s.at("runs").get<int>());
  EXPECT_EQ(std::stoi(cells[8]), s.at("seeds").get<int>());
  EXPECT_EQ(std::stoi(cells[9]), s.at("jobs").get<int>());
}

// One force is one job however it was spelled: a lone range (sent as f_range), the same range
// in a list with a number (sent as a list holding the range), and -0 for 0. The client used to
// expand mixed lists itself (min * pow(max/min, t)) while the server expanded f_range with
// exp(log ...): 9 of the 10 interior forces differed in the last bits and ran again. Nothing runs
// here: reuse is decided at submission.
TEST_F(EndToEnd, EverySpellingOfAForceRangeReusesEveryJob) {
  const std::vector<std::string> common = {"--phi0", "0.8", "--H", "6", "--set", "L=6", "--json"};
  auto submit = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "submit");
    args.insert(args.end(), common.begin(), common.end());
    const Outcome outcome = run_cli(m_url, args);
    EXPECT_EQ(outcome.code, 0) << outcome.err;
    return nlohmann::json::parse(outcome.out, nullptr, false);
  };
  const auto lone = submit({"--f", "1e-5:1e-3:12log"});
  ASSERT_EQ(lone["jobs"], 12) << lone.dump();
  EXPECT_EQ(lone["reused"], 0);
  // 1e-3 is the range's last point: a list of 12 distinct forces, all known.
  const auto mixed = submit({"--f", "1e-5:1e-3:12log,1e-3"});
  EXPECT_EQ(mixed["jobs"], 12) << mixed.dump();
  EXPECT_EQ(mixed["reused"], mixed["jobs"]);
  const auto with_zero = submit({"--f", "0,1e-5:1e-3:12log"});
  EXPECT_EQ(with_zero["jobs"], 13) << with_zero.dump();
  EXPECT_EQ(with_zero["reused"], 12);
  const auto minus_zero = submit({"--f", "-0,1e-5:1e-3:12log"});
  EXPECT_EQ(minus_zero["jobs"], 13) << minus_zero.dump();
  EXPECT_EQ(minus_zero["reused"], minus_zero["jobs"]);
}

// `jamflow jobs` lists every job with its state: queued ones right after the submit (no
// workers yet), then, once real workers ran them, the done one and the failed (numerically
// unstable) one with its reason.
TEST_F(EndToEnd, JobsShowsQueuedAndFailedJobs) {
  // 24 disks: f = 1e-3 runs in milliseconds; f = 10 goes unstable in its first production steps.
  const fs::path request = m_dir / "sweep.json";
  std::ofstream(request) << nlohmann::json{
      {"name", "jobs"},
      {"phi0", {0.8}},
      {"H", {5}},
      {"f", {1e-3, 10}},
      {"defaults",
       {{"L", 6},
        {"prep_time", 5},
        {"stop", {{"rule", "fixed"}, {"time", 20}}},
        {"max_time", 1e6}}}}.dump();
  const auto submitted = run_cli(m_url, {"submit", request.string()});
  ASSERT_EQ(submitted.code, 0) << submitted.err;
  const std::string id = submitted.out.substr(0, submitted.out.find('\n'));
  ASSERT_FALSE(id.empty());

  const auto queued = run_cli(m_url, {"jobs", id});
  ASSERT_EQ(queued.code, 0) << queued.err;
  auto lines = lines_of(queued.out);
  ASSERT_EQ(lines.size(), 4U) << queued.out;  // header, rule, two jobs
  EXPECT_EQ(lines[0].rfind("job_id  state", 0), 0U) << lines[0];
  EXPECT_NE(lines[0].find("reason"), std::string::npos) << lines[0];
  EXPECT_NE(lines[2].find("queued"), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find("queued"), std::string::npos) << lines[3];
  EXPECT_NE(queued.err.find("2 job(s): 2 queued"), std::string::npos) << queued.err;
  const auto queued_csv = run_cli(m_url, {"jobs", id, "--csv", "--state", "queued"});
  ASSERT_EQ(queued_csv.code, 0) << queued_csv.err;
  lines = lines_of(queued_csv.out);
  ASSERT_EQ(lines.size(), 3U) << queued_csv.out;
  EXPECT_EQ(lines[0], "job_id,state,phi0,H,f,seed,attempts,status,Q,Q_err,reason");
  EXPECT_NE(lines[1].find(",queued,0.8,5,0.001,1,0,"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find(",queued,0.8,5,10,1,0,"), std::string::npos) << lines[2];

  start_workers();
  EXPECT_EQ(reap(m_worker_pid, 0, 120), 0) << read_file(m_dir / "worker.log");  // --idle-exit
  m_worker_pid = -1;

  const auto finished = run_cli(m_url, {"jobs", id, "--csv"});
  ASSERT_EQ(finished.code, 0) << finished.err;
  lines = lines_of(finished.out);
  ASSERT_EQ(lines.size(), 3U) << finished.out;
  EXPECT_NE(lines[1].find(",done,0.8,5,0.001,1,1,"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find(",failed,0.8,5,10,1,1,unstable,"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find(",unstable: "), std::string::npos) << lines[2];  // the reason, last column
  EXPECT_NE(finished.err.find("2 job(s): 1 done, 1 failed"), std::string::npos) << finished.err;

  const auto failed = run_cli(m_url, {"jobs", id, "--state", "failed"});
  ASSERT_EQ(failed.code, 0) << failed.err;
  lines = lines_of(failed.out);
  ASSERT_EQ(lines.size(), 3U) << failed.out;
  EXPECT_NE(lines[2].find("failed"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find("unstable: "), std::string::npos) << lines[2];

  const auto as_json = run_cli(m_url, {"jobs", id, "--json", "--state", "failed,done"});
  ASSERT_EQ(as_json.code, 0) << as_json.err;
  const auto answer = nlohmann::json::parse(as_json.out);
  EXPECT_EQ(answer.at("sweep_id").dump(), id);
  ASSERT_EQ(answer.at("jobs").size(), 2U);
  EXPECT_EQ(answer.at("jobs")[1].at("state"), "failed");
  EXPECT_TRUE(answer.at("jobs")[1].at("unstable_quantity").is_string()) << answer.dump();
  EXPECT_TRUE(answer.at("jobs")[0].at("Q").is_number()) << answer.dump();

  const auto none = run_cli(m_url, {"jobs", id, "--state", "cancelled"});
  EXPECT_EQ(none.code, 0) << none.err;
  EXPECT_EQ(none.out, "no jobs in state cancelled\n");

  const auto bad = run_cli(m_url, {"jobs", id, "--state", "bogus"});
  EXPECT_EQ(bad.code, k_exit_refused);
  EXPECT_EQ(bad.out, "");
  EXPECT_EQ(lines_of(bad.err).size(), 1U) << bad.err;
  EXPECT_NE(bad.err.find("state"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("cancelled"), std::string::npos) << bad.err;  // names the allowed values
  const auto missing = run_cli(m_url, {"jobs", "999"});
  EXPECT_EQ(missing.code, k_exit_refused);
  EXPECT_EQ(lines_of(missing.err).size(), 1U) << missing.err;
}

}  // namespace
}  // namespace jamflow::client
