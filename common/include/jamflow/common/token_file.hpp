// The bearer-token file read by jamflow-server (--token-file) and by the jamflow CLI.
#pragma once

#include <optional>
#include <stdexcept>
#include <string>

namespace jamflow::common {

class TokenFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TokenFile {
  std::string token;
  // Set when the file is readable by its group or by others (a shared login node): the message
  // says so and how to fix it. The token is still returned.
  std::optional<std::string> warning;
};

inline constexpr std::size_t k_token_file_max_bytes = 4096;

// Reads the token: the file's one line with surrounding whitespace removed. Never blocks: the
// path must name a regular file (a FIFO, a directory or a device such as /dev/zero is refused
// before anything is read), of at most k_token_file_max_bytes, holding one line of visible
// ASCII characters (it travels in an HTTP header). Throws TokenFileError naming the path and
// what is wrong.
TokenFile read_token_file(const std::string& path);

}  // namespace jamflow::common
