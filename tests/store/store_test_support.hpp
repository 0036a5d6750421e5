// Helpers for the store and worker tests: temporary folders, tiny scenes, worker processes.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"

namespace jamflow::store::testing {

// A fresh folder under the system temp dir, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "jamflow-store-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    m_path = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(m_path, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (m_path / name).string(); }
  const std::filesystem::path& path() const { return m_path; }

 private:
  std::filesystem::path m_path;
};

// A scene small enough to run in milliseconds (24 disks); stop_time sets how long it runs
// (about 40 us of wall time per unit).
inline std::string tiny_scene(double f, int seed = 1, double stop_time = 20.0, double H = 6.0) {
  nlohmann::json scene = {{"phi0", 0.8},
                          {"H", H},
                          {"L", 6},
                          {"f", f},
                          {"seed", seed},
                          {"prep_time", 5},
                          {"stop", {{"rule", "fixed"}, {"time", stop_time}}},
                          {"max_time", 1e6}};
  return scene.dump();
}

// The fixed-rule stop time after which tiny_scene(0.01) has run for about `seconds` of wall
// time on this host as loaded now (measured once per process, in process, on a 2000-unit run),
// and never less than `at_least`. A test that must catch a job in the middle asks for a few
// seconds: on a quiet fast host the old fixed 12000 units took 0.4 s and the job ended before it
// could be frozen or killed; on a slow loaded one `at_least` keeps the length it always had.
inline double stop_time_lasting(double seconds, double at_least) {
  static const double units_per_second = [] {
    constexpr double probe = 2000.0;
    jamflow::Simulation simulation(jamflow::parse_scene_text(tiny_scene(0.01, 1, probe)));
    const auto start = std::chrono::steady_clock::now();
    simulation.run();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return probe / std::max(wall, 1e-3);
  }();
  return std::max(at_least, std::round(seconds * units_per_second / 1000.0) * 1000.0);
}

// Goes unstable within its first production steps (checked with `jamflow-worker run`).
inline std::string unstable_scene() { return tiny_scene(10.0, 1, 20.0, 5.0); }

inline bool wait_until(const std::function<bool()>& condition, double timeout_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < until) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return condition();
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// A result without the fields that measure wall time (the only ones that may differ between
// two bit-identical runs).
inline nlohmann::json physics_of(const std::string& result_json) {
  nlohmann::json result = nlohmann::json::parse(result_json);
  result.erase("wall_seconds");
  result.erase("particle_steps_per_s");
  return result;
}

// A child process running argv (argv[0] a path), stdout and stderr appended to log_path. The
// destructor kills (SIGKILL) and reaps it if it still runs. own_process_group: it leads its own
// process group, so kill_group() ends it with every process it forked (a node lost at once).
class ChildProcess {
 public:
  ChildProcess(std::vector<std::string> argv, const std::string& log_path, bool own_process_group = false) {
    m_pid = ::fork();
    if (m_pid < 0) throw std::runtime_error("fork failed");
    if (m_pid == 0) {
      if (own_process_group) ::setpgid(0, 0);
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, STDOUT_FILENO);
        ::dup2(fd, STDERR_FILENO);
      }
      std::vector<char*> args;
      for (std::string& arg : argv) args.push_back(arg.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~ChildProcess() {
    if (m_pid > 0 && !m_status) {
      ::kill(m_pid, SIGKILL);
      int status = 0;
      ::waitpid(m_pid, &status, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return m_pid; }
  void signal(int number) const { ::kill(m_pid, number); }
  // SIGKILL to its whole process group at once (with own_process_group).
  void kill_group() const { ::kill(-m_pid, SIGKILL); }
  // The wait status once the process ended within timeout_s; nullopt if it still runs.
  std::optional<int> wait(double timeout_s) {
    if (m_status) return m_status;
    wait_until(
        [&] {
          int status = 0;
          if (::waitpid(m_pid, &status, WNOHANG) == m_pid) m_status = status;
          return m_status.has_value();
        },
        timeout_s);
    return m_status;
  }
  // True when it ended by exit(0) within timeout_s.
  bool exited_cleanly(double timeout_s) {
    const std::optional<int> status = wait(timeout_s);
    return status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0;
  }

 private:
  pid_t m_pid = -1;
  std::optional<int> m_status;
};

// The built jamflow-worker with `args`.
class Process : public ChildProcess {
 public:
  Process(const std::vector<std::string>& args, const std::string& log_path)
      : ChildProcess(with_worker_binary(args), log_path) {}

 private:
  static std::vector<std::string> with_worker_binary(std::vector<std::string> args) {
    args.insert(args.begin(), JAMFLOW_WORKER_BINARY);
    return args;
  }
};

}  // namespace jamflow::store::testing
