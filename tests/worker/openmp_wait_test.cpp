// jamflow-worker's OpenMP wait policy (worker/openmp_wait_default.hpp): a spin of 300 unless the
// user set a policy, read by libgomp itself (OMP_DISPLAY_ENV=VERBOSE prints the spin count it uses:
// 0 for passive, 300000 for its own default, 3e10 for active), and a run through the re-exec gives
// the same result.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

struct Output {
  int exit_code = -1;
  std::string text;  // stdout and stderr together
};

// Runs `environment jamflow-worker arguments` under /bin/sh with OMP_DISPLAY_ENV=VERBOSE.
Output run_worker(const std::string& environment, const std::string& arguments) {
  const std::string command = "env -u OMP_WAIT_POLICY -u GOMP_SPINCOUNT OMP_DISPLAY_ENV=VERBOSE " + environment + " " +
                              std::string(JAMFLOW_WORKER) + " " + arguments + " 2>&1";
  Output output;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return output;
  char buffer[4096];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output.text.append(buffer, n);
  const int status = ::pclose(pipe);
  output.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return output;
}

// The spin count libgomp printed last (the process image that ran main's work).
std::string spin_count(const std::string& text) {
  const std::string key = "GOMP_SPINCOUNT = '";
  const std::size_t at = text.rfind(key);
  if (at == std::string::npos) return "not printed";
  const std::size_t from = at + key.size();
  return text.substr(from, text.find('\'', from) - from);
}

TEST(OpenMpWait, SpinsBrieflyWhenTheUserSetsNone) {
  const Output output = run_worker("", "--help");
  EXPECT_EQ(output.exit_code, 0) << output.text;
  EXPECT_EQ(spin_count(output.text), "300") << output.text;
}

TEST(OpenMpWait, KeepsThePolicyOrSpinCountTheUserSet) {
  EXPECT_EQ(spin_count(run_worker("OMP_WAIT_POLICY=active", "--help").text), "30000000000");
  EXPECT_EQ(spin_count(run_worker("GOMP_SPINCOUNT=1234", "--help").text), "1234");
}

TEST(OpenMpWait, ARunThroughTheReExecGivesTheResultOfARunWithThePolicySet) {
  const fs::path dir = fs::temp_directory_path() / ("jamflow-omp-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string scene = (dir / "scene.json").string();
  std::ofstream(scene) << R"({"phi0": 0.85, "H": 10, "L": 10, "f": 2e-3, "seed": 4, "prep_time": 50,)"
                       << R"( "threads": 2, "stop": {"rule": "fixed", "time": 200}})";
  const auto result_of = [&](const std::string& environment, const std::string& name) {
    const std::string out = (dir / name).string();
    const Output output = run_worker(environment, "run " + scene + " --out " + out);
    EXPECT_EQ(output.exit_code, 0) << output.text;
    std::ifstream in(out);
    nlohmann::json result = nlohmann::json::parse(in, nullptr, false);
    if (result.is_object()) {
      result.erase("wall_seconds");
      result.erase("particle_steps_per_s");
    }
    return result;
  };
  const nlohmann::json re_executed = result_of("", "default.json");
  const nlohmann::json set_by_user = result_of("OMP_WAIT_POLICY=passive", "passive.json");
  ASSERT_TRUE(re_executed.is_object());
  EXPECT_EQ(re_executed.at("status"), "flowing");
  EXPECT_EQ(re_executed, set_by_user);
  fs::remove_all(dir);
}

}  // namespace
