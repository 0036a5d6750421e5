// Judging an output path before anything is written to it.
#include "output_target.hpp"

#include <sys/stat.h>

#include <filesystem>
#include <stdexcept>

#include "jamflow/common/file_identity.hpp"

namespace jamflow::worker {

OutputTarget resolve_output_target(const std::string& option, const std::string& path) {
  struct stat link_info {};
  if (::lstat(path.c_str(), &link_info) != 0) return {path, std::nullopt};  // new file
  OutputTarget target{path, std::nullopt};
  if (S_ISLNK(link_info.st_mode)) {
    std::error_code ec;
    // The file the chain of links ends at (it may not exist yet: weakly_canonical).
    const std::filesystem::path resolved = std::filesystem::weakly_canonical(path, ec);
    if (ec)
      throw std::invalid_argument(option + " '" + path +
                                  "' is a symbolic link that cannot be followed: " + ec.message());
    target.path = resolved.string();
    target.notice = option + " '" + path + "' is a symbolic link: writing the file it names, '" + target.path + "'";
  }
  struct stat info {};
  if (::stat(target.path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) {
    throw std::invalid_argument(option + " '" + path + "' is " + common::file_kind(info.st_mode) +
                                "; it must name a regular file (or a new one): writing would replace it");
  }
  return target;
}

}  // namespace jamflow::worker
