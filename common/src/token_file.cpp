// Reading a token file without blocking on odd files, and judging its permissions.
#include "jamflow/common/token_file.hpp"
#include "jamflow/common/file_identity.hpp"
#include "jamflow/common/file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace jamflow::common {

TokenFile read_token_file(const std::string& path) {
  const std::string where = "the token file '" + path + "'";
  // O_NONBLOCK: opening a FIFO with no writer must not hang; fstat then refuses it.
  const FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY));
  const int raw = fd.get();
  if (raw < 0) throw TokenFileError("cannot open " + where + ": " + std::strerror(errno));
  struct stat info {};
  if (::fstat(raw, &info) != 0) throw TokenFileError("cannot stat " + where + ": " + std::strerror(errno));
  if (!S_ISREG(info.st_mode)) {
    throw TokenFileError(where + " is " + common::file_kind(info.st_mode) +
                         "; it must be a regular file holding the token");
  }
  if (static_cast<std::size_t>(info.st_size) > k_token_file_max_bytes) {
    throw TokenFileError(where + " holds " + std::to_string(info.st_size) + " bytes; a token file holds at most " +
                         std::to_string(k_token_file_max_bytes));
  }
  std::string text(k_token_file_max_bytes + 1, '\0');
  std::size_t size = 0;
  while (size < text.size()) {
    const ssize_t n = ::read(raw, text.data() + size, text.size() - size);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw TokenFileError("cannot read " + where + ": " + std::strerror(errno));
    if (n == 0) break;
    size += static_cast<std::size_t>(n);
  }
  if (size > k_token_file_max_bytes) {
    throw TokenFileError(where + " grew past " + std::to_string(k_token_file_max_bytes) + " bytes while read");
  }
  text.resize(size);
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) throw TokenFileError(where + " is empty; it must hold the token on one line");
  const auto last = text.find_last_not_of(" \t\r\n");
  TokenFile out;
  out.token = text.substr(first, last - first + 1);
  for (const char c : out.token) {
    if (c == '\r' || c == '\n') throw TokenFileError(where + " must hold one line (the token), found several");
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x21 || byte > 0x7e) {
      throw TokenFileError(where + " must hold visible ASCII characters only (no spaces or control bytes)");
    }
  }
  if ((info.st_mode & (S_IRGRP | S_IROTH)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%03o", static_cast<unsigned>(info.st_mode & 0777));
    out.warning = where + " is readable by " + std::string((info.st_mode & S_IROTH) != 0 ? "every user" : "its group") +
                  " (mode " + mode + "); anyone who reads it can submit and cancel sweeps: chmod 600 '" + path + "'";
  }
  return out;
}

}  // namespace jamflow::common
