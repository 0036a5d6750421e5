// `jamflow watch`: follows a sweep until it ends.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>

#include "api_client.hpp"

namespace jamflow::client {

struct WatchOptions {
  double interval_s = 1.0;    // between polls
  double log_every_s = 30.0;  // non-terminal: a line at least this often, and whenever a job finishes
  bool terminal = false;      // redraw one bar in place ("\r"); otherwise plain lines, no control codes
  int max_unreachable = 10;   // consecutive failed polls tolerated (a server restart) before giving up
};

// Polls GET /v1/sweeps/{id} until nothing is queued or running. Ends with a summary line
// ("sweep 7 ended: 20 done, 0 failed, 0 cancelled (watched for 3m12s)"); an fc_search sweep
// ends when its search does. Returns k_exit_ok when every job is done, k_exit_failed when some
// failed or were cancelled; throws CliError for request failures
// (an unreachable server only after max_unreachable polls in a row).
int watch_sweep(const ApiClient& api, const std::string& id, const WatchOptions& options, std::ostream& out);

}  // namespace jamflow::client
