// Classifies an exception as an environment fault by errno (see environment_fault.hpp).
#include "environment_fault.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string_view>

namespace jamflow::worker {

namespace {

constexpr int k_environment_errnos[] = {ENOSPC, EDQUOT, EROFS, EACCES, EPERM, ENOTDIR, ENOENT};

std::string describe(int code) {
  switch (code) {
    case ENOSPC: return "no space left on the device";
    case EDQUOT: return "disk quota exceeded";
    case EROFS: return "read-only file system";
    case EACCES:
    case EPERM: return "permission denied";
    case ENOTDIR: return "the data folder is not a directory";
    case ENOENT: return "the data folder is gone";
    default: return std::strerror(code);
  }
}

}  // namespace

std::optional<std::string> environment_fault(const std::exception& error) {
  if (const auto* fs = dynamic_cast<const std::filesystem::filesystem_error*>(&error)) {
    for (int code : k_environment_errnos) {
      if (fs->code().value() == code) return describe(code);
    }
    return std::nullopt;
  }
  const std::string_view message = error.what();
  for (int code : k_environment_errnos) {
    if (message.find(std::strerror(code)) != std::string_view::npos) return describe(code);
  }
  // SQLite's own words for SQLITE_FULL and SQLITE_READONLY.
  if (message.find("database or disk is full") != std::string_view::npos) return describe(ENOSPC);
  if (message.find("attempt to write a readonly database") != std::string_view::npos) return describe(EROFS);
  return std::nullopt;
}

}  // namespace jamflow::worker
