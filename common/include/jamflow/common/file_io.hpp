// Whole-file reads, atomic whole-file writes and the file-descriptor owner, for every part
// that keeps files (the worker's checkpoints, results and spool, the server's lease states, the
// token file, the lock file). The kernel keeps its own copy (it depends on no project code).
#pragma once

#include <sys/types.h>

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace jamflow::common {

// A failed file operation. The message is "<what> '<path>': <strerror text>", so that a reader
// of the message (worker/environment_fault) can tell a full or read-only disk from the rest.
class FileError : public std::runtime_error {
 public:
  FileError(const std::string& what, const std::string& path, int error_number);
  int error_number() const { return m_error_number; }

 private:
  int m_error_number;
};

// Owns one file descriptor and closes it on destruction (a close error there is ignored: a
// destructor does not throw; call close() to see it). Move-only; -1 holds nothing.
class FileDescriptor {
 public:
  FileDescriptor() = default;
  explicit FileDescriptor(int fd) : m_fd(fd) {}
  ~FileDescriptor();
  FileDescriptor(FileDescriptor&& other) noexcept;
  FileDescriptor& operator=(FileDescriptor&& other) noexcept;
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;

  int get() const { return m_fd; }
  bool valid() const { return m_fd >= 0; }
  // Gives the descriptor up without closing it.
  int release();
  // Closes now; returns 0, or the errno of a failed close(2). The descriptor is gone either way.
  int close();

 private:
  int m_fd = -1;
};

// Writes all of `bytes` to `fd`, retrying short writes and EINTR; returns 0 or the errno.
int write_all(int fd, std::string_view bytes);

// The whole file as bytes. Throws FileError ("cannot open" / "cannot read") naming the path.
std::string read_file(const std::string& path);
std::vector<unsigned char> read_file_bytes(const std::string& path);

// Replaces `path` with `bytes` atomically: a temporary file of its own beside it
// (<path>.tmp.<pid>.<n>, created with `mode` less the umask), written whole, fsync, rename onto
// `path`, then fsync of the folder. A crash leaves the old file or the new one, never a torn one;
// two threads writing the same path leave one whole version. Throws FileError naming the step
// and the file; the temporary is removed on every failure.
void write_file_atomically(const std::string& path, std::string_view bytes, mode_t mode = 0644);
void write_file_atomically(const std::string& path, const std::vector<unsigned char>& bytes, mode_t mode = 0644);

// The folder that holds `path` ("." for a bare name).
std::string folder_of(const std::string& path);

// fsync of the folder that holds `path`, so that a rename into it is on disk; best effort (a
// folder that cannot be opened or synced is left as it is).
void sync_folder_of(const std::string& path);

}  // namespace jamflow::common
