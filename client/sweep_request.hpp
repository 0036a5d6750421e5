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
  std::optional<double> rel_tol;      // for --fc-search
  std::vector<std::string> settings;  // "key=value" scene defaults (--set L=20)
  std::optional<std::string> seeds;   // "1,2,3"
  std::optional<int> priority;
};

// A list of numbers: "a,b,c", where each item is a number or a range "min:max:COUNTlog" /
// "min:max:COUNTlin" (COUNT points, both ends included; log spacing needs 0 < min).
// Throws CliError (k_exit_usage) naming `what` on a malformed item.
std::vector<double> parse_number_list(const std::string& text, const std::string& what);

// A single range item "min:max:COUNTlog|lin" as {min, max, count, spacing}; nullopt when
// `text` is not exactly one range.
std::optional<nlohmann::json> parse_range(const std::string& text, const std::string& what);

// The request body. A lone f range is sent as f_range (the server expands it); several items
// are expanded here into an f list. --fc-search sends fc_search ({rel_tol} when given);
// both or neither of --f and --fc-search is a usage error. Scene defaults go under
// "defaults", numbers parsed as JSON ("L=20", "stop={\"rule\":\"fixed\",\"time\":100}").
nlohmann::json sweep_request_from_flags(const SweepFlags& flags);

// A sweep file: must be a JSON object. Throws CliError (k_exit_usage) otherwise.
nlohmann::json sweep_request_from_file(const std::string& path);

}  // namespace jamflow::client
