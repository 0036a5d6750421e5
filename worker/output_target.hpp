// Where `jamflow-worker run --out/--snapshot FILE` may write: a new file, a regular file it
// replaces atomically, or (through a symbolic link) the regular file the link names.
#pragma once

#include <optional>
#include <string>

namespace jamflow::worker {

struct OutputTarget {
  std::string path;                   // what to write atomically (the link's target for a link)
  std::optional<std::string> notice;  // set for a symbolic link: says which file is written
};

// Judged before the run starts, so a refusal costs nothing. Throws std::invalid_argument naming
// the option and the path when the target (or the file a link names) exists and is not a
// regular file (a device, a FIFO, a directory, a socket): an atomic rename would replace it.
OutputTarget resolve_output_target(const std::string& option, const std::string& path);

}  // namespace jamflow::worker
