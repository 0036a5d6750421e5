// An exclusive flock(2) on a lock file, RAII (exclusive_lock.hpp).
#include "jamflow/common/exclusive_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace jamflow::common {

namespace {

// The pid the holder wrote into the file, as text; "an unknown process" when unreadable.
std::string holder_of(int fd) {
  char buffer[32] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
  std::string text = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string();
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) return "an unknown process";
  return "pid " + text;
}

}  // namespace

ExclusiveLock::ExclusiveLock(const std::string& lock_path, const std::string& what, const std::string& remedy) {
  m_fd = FileDescriptor(::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600));
  if (!m_fd.valid()) {
    throw std::runtime_error("cannot open the lock file " + lock_path + " for " + what + ": " + std::strerror(errno));
  }
  if (::flock(m_fd.get(), LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string holder = holder_of(m_fd.get());
    if (error == EWOULDBLOCK) {
      throw std::runtime_error(what + " is locked by " + holder + " (lock file " + lock_path + "): " + remedy);
    }
    throw std::runtime_error("cannot lock " + lock_path + " for " + what + ": " + std::strerror(error));
  }
  // The holder's pid for a refused neighbour's message; when this write fails the lock holds
  // all the same and that message says "an unknown process".
  const std::string pid = std::to_string(::getpid()) + "\n";
  const bool written = ::ftruncate(m_fd.get(), 0) == 0 &&
                       ::pwrite(m_fd.get(), pid.data(), pid.size(), 0) == static_cast<ssize_t>(pid.size());
  (void)written;
}

}  // namespace jamflow::common
