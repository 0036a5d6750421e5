// jamflow-worker run/export as a user drives them: exit codes, messages, SIGTERM and resume.
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

class WorkerCli : public ::testing::Test {
 protected:
  void SetUp() override {
    m_dir = fs::temp_directory_path() / ("jamflow-cli-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(m_dir);
  }
  void TearDown() override { fs::remove_all(m_dir); }

  std::string file(const std::string& name, const std::string& text) {
    std::string path = (m_dir / name).string();
    std::ofstream(path) << text;
    return path;
  }
  std::string path(const std::string& name) const { return (m_dir / name).string(); }
  static std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }
  // Runs the worker with stdout and stderr to files; returns the exit status.
  int worker(const std::string& arguments) {
    const std::string command =
        std::string(JAMFLOW_WORKER) + " " + arguments + " >" + path("stdout") + " 2>" + path("stderr");
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  std::string err() const { return slurp(path("stderr")); }
  std::string out() const { return slurp(path("stdout")); }

  fs::path m_dir;
};

constexpr const char* k_small =
    R"({"phi0": 0.85, "H": 10, "L": 10, "f": 2e-3, "seed": 4, "prep_time": 50, "stop": {"rule": "fixed", "time": 400}})";

nlohmann::json without_wall_clock(nlohmann::json result) {
  result.erase("wall_seconds");
  result.erase("particle_steps_per_s");
  return result;
}

TEST_F(WorkerCli, RunsASceneAndPrintsItsResult) {
  EXPECT_EQ(worker("run " + file("scene.json", k_small)), 0) << err();
  const auto result = nlohmann::json::parse(out());
  EXPECT_EQ(result.at("status"), "flowing");
  EXPECT_EQ(result.at("N").get<int>() % 2, 0);
  EXPECT_EQ(worker("run " + file("scene.json", k_small) + " --out " + path("result.json") + " --snapshot " +
                   path("final.xyz")),
            0);
  EXPECT_EQ(without_wall_clock(nlohmann::json::parse(slurp(path("result.json")))), without_wall_clock(result));
  std::istringstream xyz(slurp(path("final.xyz")));
  int atoms = 0;
  xyz >> atoms;
  EXPECT_EQ(atoms, result.at("N").get<int>() + 2 * 10) << "mobile disks plus two plates of L disks";
}

TEST_F(WorkerCli, AnUnknownKernelPathExitsTwoBeforeRunningAndNamesTheAllowedPaths) {
  const std::string scene = file("scene.json", k_small);  // valid: RunsASceneAndPrintsItsResult runs it
  const std::string command = "JAMFLOW_KERNEL_PATH=avx9000 " + std::string(JAMFLOW_WORKER) + " run " + scene +
                              " --out " + path("result.json") + " 2>" + path("stderr");
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal: the bad value must be refused, not abort the run";
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(err().find("JAMFLOW_KERNEL_PATH 'avx9000'"), std::string::npos) << err();
  // A portable build lists generic, avx2, avx512 as this CPU runs them; a -march=native one "native".
  EXPECT_NE(err().find("; allowed: "), std::string::npos) << err();
  EXPECT_TRUE(err().find("generic") != std::string::npos || err().find("native") != std::string::npos) << err();
  EXPECT_FALSE(fs::exists(path("result.json")));
}

TEST_F(WorkerCli, InvalidSceneExitsTwoNamingTheField) {
  EXPECT_EQ(worker("run " + file("bad.json", R"({"phi0": 1.3, "H": 10, "f": 0})")), 2);
  EXPECT_NE(err().find("phi0"), std::string::npos) << err();
  EXPECT_NE(err().find("(0, 0.95]"), std::string::npos) << err();
  EXPECT_EQ(worker("run " + file("bad.json", R"({"phi0": 0.8, "H": 10, "f": 0, "tempreature": 3})")), 2);
  EXPECT_NE(err().find("tempreature"), std::string::npos) << err();
  EXPECT_EQ(worker("run " + path("missing.json")), 2);
  EXPECT_EQ(worker("run"), 2);
}

// The sparse giant (43,014 disks in L x H = 1e5 x 5000, a 3 GB cell grid) once aborted the
// worker with an uncaught std::bad_alloc; now it is an invalid scene, refused before allocating.
TEST_F(WorkerCli, AScenePastTheMemoryLimitExitsTwoNamingTheField) {
  EXPECT_EQ(worker("run " + file("giant.json", R"({"phi0": 1e-4, "H": 5000, "L": 100000, "f": 1e-3})")), 2);
  EXPECT_NE(err().find('L'), std::string::npos) << err();
  EXPECT_NE(err().find("more than the limit of 2 GiB"), std::string::npos) << err();
}

TEST_F(WorkerCli, UnstableRunExitsThreeWithItsReason) {
  EXPECT_EQ(worker("run " + file("wild.json", R"({"phi0": 0.9, "H": 6, "L": 6, "f": 10, "dt": 0.2, "prep_time": 0})")),
            3);
  const auto result = nlohmann::json::parse(out());
  EXPECT_EQ(result.at("status"), "unstable");
  EXPECT_NE(err().find("unstable"), std::string::npos);
}

TEST_F(WorkerCli, SigtermCheckpointsAndTheResumedRunIsBitIdentical) {
  const std::string scene = file("scene.json", R"({"phi0": 0.85, "H": 20, "L": 40, "f": 1e-3, "seed": 4,
                                                  "stop": {"rule": "fixed", "time": 3000}})");
  ASSERT_EQ(worker("run " + scene + " --out " + path("reference.json")), 0) << err();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::execl(JAMFLOW_WORKER, JAMFLOW_WORKER, "run", scene.c_str(), "--checkpoint", path("run.ckpt").c_str(), "--out",
            path("resumed.json").c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  ::kill(child, SIGTERM);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 0) GTEST_SKIP() << "the run finished before the signal; machine too fast for this test";
  EXPECT_EQ(WEXITSTATUS(status), 5);
  ASSERT_TRUE(fs::exists(path("run.ckpt")));
  EXPECT_EQ(worker("run " + scene + " --checkpoint " + path("run.ckpt") + " --out " + path("resumed.json")), 0)
      << err();
  EXPECT_NE(err().find("resumed from checkpoint"), std::string::npos) << err();
  EXPECT_EQ(without_wall_clock(nlohmann::json::parse(slurp(path("resumed.json")))),
            without_wall_clock(nlohmann::json::parse(slurp(path("reference.json")))));
}

TEST_F(WorkerCli, DamagedCheckpointIsRefused) {
  const std::string scene = file("scene.json", k_small);
  std::string bytes = "JFCKPT01 this is not a checkpoint at all, only text that starts like one";
  file("bad.ckpt", bytes);
  EXPECT_EQ(worker("run " + scene + " --checkpoint " + path("bad.ckpt")), 4);
  EXPECT_NE(err().find("refusing checkpoint"), std::string::npos) << err();
}

TEST_F(WorkerCli, ExportsXyzAndLammpsData) {
  const std::string scene = file("scene.json", k_small);
  EXPECT_EQ(worker("export " + scene + " --stage relaxed --xyz " + path("s.xyz") + " --lammps-data " + path("s.data")),
            0)
      << err();
  const std::string data = slurp(path("s.data"));
  EXPECT_NE(data.find("3 atom types"), std::string::npos);
  EXPECT_NE(data.find("Atoms # sphere"), std::string::npos);
  EXPECT_NE(data.find("Velocities"), std::string::npos);
  EXPECT_NE(slurp(path("s.xyz")).find("Properties=species:S:1:pos:R:3"), std::string::npos);
}

}  // namespace

namespace {

bool is_fifo(const std::string& path) { return fs::is_fifo(fs::symlink_status(path)); }

}  // namespace

// Issue 17, finding 8: --out renamed a temporary file over whatever was there.
TEST_F(WorkerCli, OutRefusesATargetThatIsNotARegularFile) {
  const std::string scene = file("scene.json", k_small);
  const std::string fifo = path("result.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(worker("run " + scene + " --out " + fifo), 2) << err();
  EXPECT_TRUE(is_fifo(fifo)) << "the FIFO was replaced";
  EXPECT_NE(err().find("--out"), std::string::npos) << err();
  EXPECT_NE(err().find("a FIFO"), std::string::npos) << err();
  fs::create_directories(path("result.dir"));
  EXPECT_EQ(worker("run " + scene + " --out " + path("result.dir")), 2) << err();
  EXPECT_NE(err().find("a directory"), std::string::npos) << err();
  EXPECT_EQ(worker("run " + scene + " --snapshot " + fifo), 2) << err();
  EXPECT_TRUE(is_fifo(fifo));
}

TEST_F(WorkerCli, OutThroughASymbolicLinkWritesTheFileItNamesAndSaysSo) {
  const std::string scene = file("scene.json", k_small);
  const std::string real = file("real.json", "old");
  fs::create_symlink(real, path("link.json"));
  ASSERT_EQ(worker("run " + scene + " --out " + path("link.json")), 0) << err();
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(path("link.json")))) << "the link was replaced by a file";
  EXPECT_NE(err().find("symbolic link"), std::string::npos) << err();
  EXPECT_NE(err().find("real.json"), std::string::npos) << err();
  const auto result = nlohmann::json::parse(slurp(real));
  EXPECT_TRUE(result.contains("Q"));
}

// Issue 17, finding 6: a worker started on a missing database created an empty one and exited
// with "nothing left to claim".
TEST_F(WorkerCli, WorkNeverCreatesADatabaseUnlessAskedTo) {
  const std::string db = path("missing.db");
  EXPECT_EQ(worker("work --db " + db + " --data " + path("data") + " --procs 1 --idle-exit"), 1) << err();
  EXPECT_FALSE(fs::exists(db)) << "the worker created a database";
  EXPECT_NE(err().find("no job database"), std::string::npos) << err();
  EXPECT_NE(err().find("--create"), std::string::npos) << err();
  EXPECT_EQ(worker("work --db " + db + " --data " + path("data") + " --procs 1 --idle-exit --create"), 0) << err();
  EXPECT_TRUE(fs::exists(db));
}

TEST_F(WorkerCli, WorkStopsWhenItsDatabaseIsDeleted) {
  const std::string db = path("queue.db");
  ASSERT_EQ(worker("work --db " + db + " --data " + path("data") + " --procs 1 --idle-exit --create"), 0) << err();
  const std::string command = std::string(JAMFLOW_WORKER) + " work --db " + db + " --data " + path("data") +
                              " --procs 1 --poll-seconds 0.05 >" + path("stdout") + " 2>" + path("stderr") +
                              " & echo $! > " + path("pid");
  ASSERT_EQ(std::system(command.c_str()), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  fs::remove(db);
  const pid_t pid = std::stoi(slurp(path("pid")));
  bool gone = false;
  for (int i = 0; i < 100 && !gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    gone = ::kill(pid, 0) != 0;
  }
  if (!gone) ::kill(pid, SIGKILL);
  EXPECT_TRUE(gone) << "the worker kept serving a deleted database: " << err();
  EXPECT_NE(err().find("was deleted"), std::string::npos) << err();
  EXPECT_FALSE(fs::exists(db)) << "the worker created a new database";
}
