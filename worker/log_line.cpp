// One log line per write(2) (see log_line.hpp).
#include "log_line.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>

namespace jamflow::worker {

void log_line(const char* format, ...) {
  char line[1024];
  std::va_list args;
  va_start(args, format);
  const int length = std::vsnprintf(line, sizeof line - 1, format, args);
  va_end(args);
  std::size_t size = length < 0 ? 0 : std::min<std::size_t>(static_cast<std::size_t>(length), sizeof line - 2);
  line[size++] = '\n';
  [[maybe_unused]] const ssize_t written = ::write(STDERR_FILENO, line, size);
}

}  // namespace jamflow::worker
