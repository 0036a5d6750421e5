// One log line on stderr, written with a single write(2) so that lines of concurrent processes
// and threads never mix.
#pragma once

namespace jamflow::worker {

void log_line(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace jamflow::worker
