// Operator log lines on stderr, shared by jamflow-server and jamflow-worker:
//
//   2026-12-16T20:04:20.123Z INFO worker=3 job=17 hash=9f2c... claim attempt 1: phi0=0.85 ...
//
// an ISO 8601 UTC timestamp with milliseconds, a level (INFO, WARN, ERROR), then the message,
// whose ids are key=value words (worker=, job=, sweep=, family=) so that `grep job=17` finds a
// job's whole story. Each line is one write(2) of at most k_log_line_max bytes, so lines of
// concurrent processes and threads never mix. A line takes no lock and allocates nothing, so a
// process forked while another thread logs can log (spdlog cannot: docs/records/log-2026-12-25/).
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace jamflow::common {

enum class LogLevel { info, warn, error };

inline constexpr std::size_t k_log_line_max = 2048;

const char* log_level_name(LogLevel level);

// "2026-12-16T20:04:20.123Z INFO " for that moment and level.
std::string log_prefix(LogLevel level, std::chrono::system_clock::time_point when);

void log_info(const char* format, ...) __attribute__((format(printf, 1, 2)));
void log_warn(const char* format, ...) __attribute__((format(printf, 1, 2)));
void log_error(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace jamflow::common
