// The client's only link to jamflow: JSON over HTTP to jamflow-server (docs/api.md).
#pragma once

#include <optional>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace jamflow::client {

// Exit statuses of the CLI, one per kind of failure, so scripts can tell them apart.
enum ExitCode : int {
  k_exit_ok = 0,
  k_exit_failed = 1,       // the command ran but its answer is a failure (e.g. a sweep with failed jobs)
  k_exit_usage = 2,        // bad arguments or input files, refused before any request
  k_exit_unreachable = 3,  // no answer from the server
  k_exit_refused = 4,      // the server answered 4xx
  k_exit_server = 5,       // the server answered 5xx, or something that is not JSON
};

// A failure to report: one lower-case line (no trailing newline) and the exit status.
class CliError : public std::runtime_error {
 public:
  CliError(ExitCode code, const std::string& message) : std::runtime_error(message), m_code(code) {}
  ExitCode code() const { return m_code; }

 private:
  ExitCode m_code;
};

struct ServerConfig {
  std::string url = "http://127.0.0.1:8080";  // scheme://host[:port], no path
  std::optional<std::string> token;           // sent as "Authorization: Bearer <token>"
  int timeout_s = 30;                         // connect and read timeouts
};

// Reads a token file: its content with surrounding whitespace removed. Throws CliError
// (k_exit_usage) when the file cannot be read or holds no token.
std::string read_token_file(const std::string& path);

// One request per call, with a fresh connection. Every call returns the parsed JSON body of
// a 2xx answer (null for an empty body) or throws CliError with one line that says what went
// wrong: an unreachable server (k_exit_unreachable), a 4xx with the server's own `error`
// and `field` (k_exit_refused), a 5xx or a body that is not JSON (k_exit_server).
class ApiClient {
 public:
  explicit ApiClient(ServerConfig config);
  nlohmann::json get(const std::string& path) const;
  nlohmann::json post(const std::string& path, const nlohmann::json& body) const;
  nlohmann::json del(const std::string& path) const;
  // A 2xx answer's body as text (e.g. /metrics); failures as for get().
  std::string get_text(const std::string& path) const;
  const std::string& url() const { return m_config.url; }

 private:
  ServerConfig m_config;
};

// Percent-encodes a path segment or query value (ids come from the user).
std::string url_encode(const std::string& text);

// The message of a refused or failed request, from its status and body: exposed for tests.
std::string describe_http_error(int status, const std::string& body);

}  // namespace jamflow::client
