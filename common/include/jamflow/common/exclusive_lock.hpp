// "Only one process of this kind works on this file": an exclusive flock(2) on a lock file
// beside it, held for the life of the object. The kernel drops the lock when the process dies
// however it dies (kill -9 included), so a stale lock file never blocks a restart.
#pragma once

#include <string>

#include "jamflow/common/file_io.hpp"

namespace jamflow::common {

class ExclusiveLock {
 public:
  // Takes the lock on `lock_path` (created 0600 if missing) or throws std::runtime_error naming
  // the holder's pid as written in the file: "<what> is locked by pid N (lock file P): <remedy>".
  ExclusiveLock(const std::string& lock_path, const std::string& what, const std::string& remedy);
  ExclusiveLock(const ExclusiveLock&) = delete;
  ExclusiveLock& operator=(const ExclusiveLock&) = delete;

 private:
  FileDescriptor m_fd;  // closing the last descriptor drops the flock
};

}  // namespace jamflow::common
