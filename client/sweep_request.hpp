// The POST /v1/sweeps body, from a file or from `jamflow submit` flags.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace jamflow::client {

// What `jamflow submit` was given on its command line (strings as typed).
struct SweepFlags {
  std::optional<std::string> name;
  std::string phi0;              // "0.85,0.86"
  std::string H;                 // "20,40"
  std::optional<std::string> f;  // "0,1e-4" or "1e-5:1e-3:12log" or a mix of both
  bool fc_search = false;
  std::optional<double> ci;           // for --fc-search: fc_search.ci (f50; the server checks 0.01..1)
  std::vector<std::string> settings;  // "key=value" scene defaults (--set L=20)
  std::optional<std::string> seeds;   // "1,2,3"
  std::optional<int> priority;
};

// A list "a,b,c" as the request sends it: each item a number or a range "min:max:COUNTlog" /
// "min:max:COUNTlin" (COUNT points, both ends included; log spacing needs 0 < min), sent as a
// range object {min, max, count, spacing}. The server expands ranges, in one place for every
// route, so the same force is the same double (and the same job) however it was spelled.
// Throws CliError (k_exit_usage) naming `what` on a malformed item.
nlohmann::json parse_value_list(const std::string& text, const std::string& what);

// Seeds: integers, items or lin ranges of integers ("1:5:5lin"), expanded here (exactly: the
// steps are integers).
std::vector<std::int64_t> parse_integer_list(const std::string& text, const std::string& what);

// A single range item "min:max:COUNTlog|lin" as {min, max, count, spacing}; nullopt when
// `text` is not exactly one range.
std::optional<nlohmann::json> parse_range(const std::string& text, const std::string& what);

// The request body. A lone f range is sent as f_range; several items as an f list of numbers
// and range objects (the server expands both the same way). --fc-search sends fc_search ({ci} when given);
// both or neither of --f and --fc-search is a usage error. Scene defaults go under
// "defaults", numbers parsed as JSON ("L=20", "stop={\"rule\":\"fixed\",\"time\":100}").
nlohmann::json sweep_request_from_flags(const SweepFlags& flags);

// A sweep file: must be a JSON object. Throws CliError (k_exit_usage) otherwise.
nlohmann::json sweep_request_from_file(const std::string& path);

}  // namespace jamflow::client
