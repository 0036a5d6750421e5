// INFO lines in the common log format (see log_line.hpp).
#include "log_line.hpp"

#include <cstdarg>
#include <cstdio>

namespace jamflow::worker {

void log_line(const char* format, ...) {
  char message[common::k_log_line_max];
  std::va_list args;
  va_start(args, format);
  std::vsnprintf(message, sizeof message, format, args);
  va_end(args);
  common::log_info("%s", message);
}

}  // namespace jamflow::worker
