// Device and inode comparison of a path over time.
#include "jamflow/common/file_identity.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace jamflow::common {

FileIdentity::FileIdentity(std::string path) : m_path(std::move(path)) {
  struct stat info {};
  if (::stat(m_path.c_str(), &info) != 0) {
    throw std::runtime_error("cannot stat '" + m_path + "': " + std::strerror(errno));
  }
  m_device = static_cast<unsigned long long>(info.st_dev);
  m_inode = static_cast<unsigned long long>(info.st_ino);
}

std::optional<std::string> FileIdentity::changed() const {
  struct stat info {};
  if (::stat(m_path.c_str(), &info) != 0) {
    if (errno == ENOENT)
      return "the database file '" + m_path +
             "' was deleted (the open handle writes into a file no one will read again)";
    return "cannot stat the database file '" + m_path + "': " + std::strerror(errno);
  }
  if (static_cast<unsigned long long>(info.st_dev) != m_device ||
      static_cast<unsigned long long>(info.st_ino) != m_inode) {
    return "the database file '" + m_path + "' was replaced by another file since it was opened";
  }
  return std::nullopt;
}

const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

}  // namespace jamflow::common
