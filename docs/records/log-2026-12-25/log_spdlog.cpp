// common/log's interface over spdlog 1.10 (the candidate switch, for measurement).
#include "jamflow/common/log.hpp"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <cstdarg>
#include <cstdio>

namespace jamflow::common {
namespace {
spdlog::logger& logger() {
  static std::shared_ptr<spdlog::logger> instance = [] {
    auto made = spdlog::stderr_logger_mt("jamflow");
    made->set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %v", spdlog::pattern_time_type::utc);
    return made;
  }();
  return *instance;
}
void write_line(LogLevel level, const char* format, std::va_list args) {
  char message[k_log_line_max];
  std::vsnprintf(message, sizeof message, format, args);
  const auto spd = level == LogLevel::error ? spdlog::level::err : level == LogLevel::warn ? spdlog::level::warn : spdlog::level::info;
  logger().log(spd, "{} {}", log_level_name(level), message);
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
std::string log_prefix(LogLevel, std::chrono::system_clock::time_point) { return {}; }
void log_info(const char* format, ...) { std::va_list a; va_start(a, format); write_line(LogLevel::info, format, a); va_end(a); }
void log_warn(const char* format, ...) { std::va_list a; va_start(a, format); write_line(LogLevel::warn, format, a); va_end(a); }
void log_error(const char* format, ...) { std::va_list a; va_start(a, format); write_line(LogLevel::error, format, a); va_end(a); }
}  // namespace jamflow::common
