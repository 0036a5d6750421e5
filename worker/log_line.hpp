// The worker's log lines: jamflow/common/log.hpp's format (ISO UTC timestamp, level, message
// with key=value ids: worker=, job=, hash=, family=), one write(2) per line so that lines of
// concurrent processes and threads never mix. log_line is INFO.
#pragma once

#include "jamflow/common/log.hpp"

namespace jamflow::worker {

using common::log_error;
using common::log_info;
using common::log_warn;

void log_line(const char* format, ...) __attribute__((format(printf, 1, 2)));

}  // namespace jamflow::worker
