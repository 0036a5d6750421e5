// "Is the file at this path still the one I opened?": the device and inode of a path, taken
// when a process opens its database and compared later (a deleted or replaced database must
// not go on being served or worked from, unnoticed).
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>

namespace jamflow::common {

class FileIdentity {
 public:
  // Records the device and inode now at `path`. Throws std::runtime_error when nothing is there.
  explicit FileIdentity(std::string path);
  // nullopt while the path still names the recorded file; otherwise what changed, as a
  // sentence ("the database file 'x' was deleted", "... was replaced by another file").
  std::optional<std::string> changed() const;
  const std::string& path() const { return m_path; }

 private:
  std::string m_path;
  unsigned long long m_device = 0, m_inode = 0;
};

// What a path that is not a regular file is, for refusals: "a directory", "a FIFO",
// "a character device", "a block device", "a socket" or "not a regular file".
const char* file_kind(mode_t mode);

}  // namespace jamflow::common
