// Faults of the machine rather than of the job: the data folder or the disk cannot take a write
// (disk full, quota, read-only file system, permission denied, the folder deleted or replaced by
// a file). A job that meets one is not at fault: the worker releases it without spending an
// attempt and backs off (work_command.cpp), and a failed periodic checkpoint only waits for the
// next interval.
#pragma once

#include <exception>
#include <optional>
#include <string>

namespace jamflow::worker {

// What kind of environment fault `error` is ("no space left on the device", ...), or nullopt
// for any other error. Reads std::filesystem_error's code, else the strerror text that
// the checkpoint writer and SQLite put in their messages.
std::optional<std::string> environment_fault(const std::exception& error);

}  // namespace jamflow::worker
