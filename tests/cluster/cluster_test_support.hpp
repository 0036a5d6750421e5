// Helpers for the cluster tests: a real jamflow-server child process on a loopback port, real
// jamflow-worker processes leasing over HTTP, and the exactly-once check on the store's history.
#pragma once

#include <signal.h>
#include <unistd.h>

#include <optional>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "../store/store_test_support.hpp"
#include "jamflow/store/job_store.hpp"

namespace jamflow::cluster_testing {

using store::testing::read_text;
using store::testing::wait_until;

// A child process running `argv` (argv[0] a path) in its own process group, output to log_path
// (store::testing::ChildProcess): kill_group() ends it with every process it forked.
class Child : public store::testing::ChildProcess {
 public:
  Child(std::vector<std::string> argv, const std::string& log_path)
      : ChildProcess(std::move(argv), log_path, /*own_process_group=*/true) {}
};

// The port a jamflow-server printed in its log ("listening on http://ADDR:PORT"), once it did.
inline std::optional<int> listening_port(const std::string& log_path, double timeout_s) {
  std::optional<int> port;
  wait_until(
      [&] {
        std::smatch match;
        const std::string text = read_text(log_path);
        static const std::regex line(R"(listening on http://[^:\s]+:(\d+))");
        if (std::regex_search(text, match, line)) port = std::stoi(match[1]);
        return port.has_value();
      },
      timeout_s);
  return port;
}

// Every job of the sweep is done, reached done exactly once in its history, and the database
// passes PRAGMA integrity_check. Returns a description of what is wrong (empty when all holds).
inline std::string exactly_once_problems(store::JobStore& store, std::int64_t sweep_id) {
  std::string problems;
  const std::string integrity = store.integrity_check();
  if (integrity != "ok") problems += "integrity_check: " + integrity + "\n";
  for (const store::JobInfo& job : store.sweep_jobs(sweep_id)) {
    const auto detail = store.get_job(job.id);
    int done = 0;
    for (const store::JobEvent& event : detail->events) done += event.to_state == "done" ? 1 : 0;
    if (job.state != store::JobState::done || done != 1) {
      problems += "job " + std::to_string(job.id) + ": state " + store::job_state_name(job.state) + ", " +
                  std::to_string(done) + " done events\n";
      for (const store::JobEvent& event : detail->events) {
        problems += "    " + event.from_state + " -> " + event.to_state + ": " + event.reason + "\n";
      }
    }
  }
  return problems;
}

}  // namespace jamflow::cluster_testing
