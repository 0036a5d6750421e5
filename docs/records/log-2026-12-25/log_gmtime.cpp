// common/src/log.cpp as of 0b4a615 (gmtime_r for the date), kept to rerun the fork measurement.
#include "jamflow/common/log.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <cstring>

namespace jamflow::common {

namespace {
void write_line(LogLevel level, const char* format, std::va_list args) {
  char line[k_log_line_max];
  const std::string prefix = log_prefix(level, std::chrono::system_clock::now());
  std::size_t size = std::min(prefix.size(), sizeof line - 2);
  std::memcpy(line, prefix.data(), size);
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
  const auto since_epoch = std::chrono::duration_cast<std::chrono::milliseconds>(when.time_since_epoch()).count();
  const std::time_t seconds = static_cast<std::time_t>(since_epoch / 1000);
  std::tm utc{};
  ::gmtime_r(&seconds, &utc);
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ %s ", utc.tm_year + 1900, utc.tm_mon + 1,
                utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, static_cast<int>(since_epoch % 1000),
                log_level_name(level));
  return text;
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
