// The JobQueue over a jamflow-server's lease API (/v1/leases/..., docs/api.md): for workers on
// machines that must not open the SQLite file (compute nodes of a cluster). Short requests only;
// a server that does not answer (refused, timed out, 5xx) is QueueUnavailable, so the worker
// keeps computing and retries; 409 is a lost lease; any other refusal is an error naming the
// server's message.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "job_queue.hpp"

namespace jamflow::worker {

// How the queue uses connections. Default: one connection per request. keep_alive: a
// connection is kept open after a request and reused by the next one made within reuse_within of
// it (one connection per calling thread at a time: the run and the heartbeat thread never share
// one); an older idle one is closed instead, before the server's own idle limit (5 s,
// guarded_listener) can close it under a request being written. A connection that failed is
// never reused. Off by default: a kept connection counts against the server's --max-connections
// while idle, so workers beyond the cap are refused until a holder lets go (bench/lease-load, 500
// workers against the default 256: 503s throughout and leases expired); with the cap above the
// worker count it measured no faster than one connection per request (docs/cluster.md).
struct HttpQueueOptions {
  bool keep_alive = false;
  std::chrono::milliseconds reuse_within{2000};
};

// url: http://HOST:PORT (no path). token_file: empty, or a file whose trimmed content is the
// bearer token. Throws std::invalid_argument for a URL of another shape, std::runtime_error for
// an unreadable or empty token file. Contacts nothing yet.
std::unique_ptr<JobQueue> open_http_queue(const std::string& url, const std::string& token_file,
                                          HttpQueueOptions options = {});

}  // namespace jamflow::worker
