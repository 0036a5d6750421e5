// Whole-file reads, atomic writes and the descriptor owner (see file_io.hpp).
#include "jamflow/common/file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <utility>

namespace jamflow::common {

namespace {

// Numbers this process's temporaries, so that two threads writing one path never share one.
std::atomic<unsigned long> g_temporary_serial{0};

template <class Bytes> Bytes read_whole(const std::string& path) {
  const FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (!fd.valid()) throw FileError("cannot open", path, errno);
  Bytes out;
  struct stat info {};
  if (::fstat(fd.get(), &info) == 0 && S_ISREG(info.st_mode)) out.reserve(static_cast<std::size_t>(info.st_size));
  char buffer[65536];
  while (true) {
    const ssize_t n = ::read(fd.get(), buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw FileError("cannot read", path, errno);
    if (n == 0) break;
    out.insert(out.end(), buffer, buffer + n);
  }
  return out;
}

}  // namespace

FileError::FileError(const std::string& what, const std::string& path, int error_number)
    : std::runtime_error(what + " '" + path + "': " + std::strerror(error_number)), m_error_number(error_number) {}

FileDescriptor::~FileDescriptor() {
  if (m_fd >= 0) ::close(m_fd);
}

FileDescriptor::FileDescriptor(FileDescriptor&& other) noexcept : m_fd(std::exchange(other.m_fd, -1)) {}

FileDescriptor& FileDescriptor::operator=(FileDescriptor&& other) noexcept {
  if (this != &other) {
    if (m_fd >= 0) ::close(m_fd);
    m_fd = std::exchange(other.m_fd, -1);
  }
  return *this;
}

int FileDescriptor::release() { return std::exchange(m_fd, -1); }

int FileDescriptor::close() {
  const int fd = std::exchange(m_fd, -1);
  if (fd < 0) return 0;
  // Linux frees the descriptor even when close(2) fails (EINTR included): never retry it.
  return ::close(fd) == 0 ? 0 : errno;
}

int write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return 0;
}

std::string read_file(const std::string& path) { return read_whole<std::string>(path); }

std::vector<unsigned char> read_file_bytes(const std::string& path) {
  return read_whole<std::vector<unsigned char>>(path);
}

void write_file_atomically(const std::string& path, std::string_view bytes, mode_t mode) {
  std::string temporary;
  FileDescriptor fd;
  // O_EXCL: a temporary left by a crashed process of the same pid is never written into.
  while (!fd.valid()) {
    temporary = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(g_temporary_serial++);
    fd = FileDescriptor(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode));
    if (!fd.valid() && errno != EEXIST) throw FileError("cannot create", temporary, errno);
  }
  auto fail = [&](const char* what, int error) {
    ::unlink(temporary.c_str());
    throw FileError(what, temporary, error);
  };
  if (const int error = write_all(fd.get(), bytes); error != 0) fail("cannot write", error);
  if (::fsync(fd.get()) != 0) fail("cannot fsync", errno);
  if (const int error = fd.close(); error != 0) fail("cannot close", error);
  if (::rename(temporary.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    throw FileError("cannot rename onto", path, error);
  }
  sync_folder_of(path);
}

void write_file_atomically(const std::string& path, const std::vector<unsigned char>& bytes, mode_t mode) {
  write_file_atomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), mode);
}

std::string folder_of(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void sync_folder_of(const std::string& path) {
  const FileDescriptor folder(::open(folder_of(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (folder.valid()) ::fsync(folder.get());
}

}  // namespace jamflow::common
