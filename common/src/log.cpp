// One timestamped, levelled log line per write(2) (see log.hpp).
#include "jamflow/common/log.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace jamflow::common {

namespace {
// Writes "2026-12-16T20:04:20.123Z INFO " into `text` (at least k_prefix_max bytes) and returns
// its length. The calendar date comes from std::chrono's civil arithmetic, not gmtime_r, which
// takes glibc's time-zone lock: a process forked while another thread held that lock would hang
// at its first log line.
constexpr std::size_t k_prefix_max = 64;
std::size_t write_prefix(char* text, LogLevel level, std::chrono::system_clock::time_point when) {
  using namespace std::chrono;
  const auto since_epoch = floor<milliseconds>(when);
  const auto day = floor<days>(since_epoch);
  const year_month_day date{day};
  const hh_mm_ss<milliseconds> time_of_day{since_epoch - day};
  const int length =
      std::snprintf(text, k_prefix_max, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ %s ", static_cast<int>(date.year()),
                    static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
                    static_cast<int>(time_of_day.hours().count()), static_cast<int>(time_of_day.minutes().count()),
                    static_cast<int>(time_of_day.seconds().count()), static_cast<int>(time_of_day.subseconds().count()),
                    log_level_name(level));
  return std::min(static_cast<std::size_t>(std::max(length, 0)), k_prefix_max - 1);
}

// No lock, no allocation: safe to call in a child forked from a process whose other threads log.
void write_line(LogLevel level, const char* format, std::va_list args) {
  char line[k_log_line_max];
  std::size_t size = write_prefix(line, level, std::chrono::system_clock::now());
  const int length = std::vsnprintf(line + size, sizeof line - 1 - size, format, args);
  // A message too long for the line is cut (vsnprintf wrote what fits).
  if (length > 0) size = std::min(size + static_cast<std::size_t>(length), sizeof line - 2);
  line[size++] = '\n';
  [[maybe_unused]] const ssize_t written = ::write(STDERR_FILENO, line, size);
}
}  // namespace

const char* log_level_name(LogLevel level) {
  switch (level) {
    case LogLevel::info: return "INFO";
    case LogLevel::warn: return "WARN";
    case LogLevel::error: return "ERROR";
  }
  return "INFO";
}

std::string log_prefix(LogLevel level, std::chrono::system_clock::time_point when) {
  char text[k_prefix_max];
  return {text, write_prefix(text, level, when)};
}

void log_info(const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  write_line(LogLevel::info, format, args);
  va_end(args);
}

void log_warn(const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  write_line(LogLevel::warn, format, args);
  va_end(args);
}

void log_error(const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  write_line(LogLevel::error, format, args);
  va_end(args);
}

}  // namespace jamflow::common
