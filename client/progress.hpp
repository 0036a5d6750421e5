// Progress of a sweep as `jamflow watch` and `jamflow status` show it.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace jamflow::client {

struct SweepProgress {
  std::string id;
  std::string name;
  std::string kind;                            // "grid" or "fc_search"
  std::map<std::string, std::int64_t> counts;  // jobs by state
  std::int64_t total = 0;
  std::int64_t finished = 0;  // done + failed + cancelled
  std::optional<double> particle_steps_done;
  std::optional<double> particle_steps_per_s;  // the sweep's running jobs' own rates, summed
  std::optional<double> particle_steps_remaining;
  std::optional<double> eta_s;
  bool ended = false;  // nothing queued or running any more (an fc_search may still add jobs)
};

// From a GET /v1/sweeps/{id} answer. Throws CliError (k_exit_server) when it lacks the job
// counts.
SweepProgress parse_sweep_progress(const nlohmann::json& sweep);

// "12m05s", "3h02m", "45s"; "-" for an unknown or negative duration.
std::string format_duration(std::optional<double> seconds);
// "1.2e+07" style rate with a unit: "12.3 M particle-steps/s".
std::string format_rate(std::optional<double> per_second);

// The terminal bar (no newline, no control codes; the caller redraws with "\r"):
// "[#########.........]  9/20 jobs  3.1 M particle-steps/s  eta 1m20s".
std::string format_progress_bar(const SweepProgress& progress, std::optional<double> rate, int bar_width = 30);
// A log line for non-terminals: "sweep 7: 9/20 jobs done (0 failed), 3.1 M particle-steps/s, eta 1m20s".
std::string format_progress_line(const SweepProgress& progress, std::optional<double> rate);

}  // namespace jamflow::client
