// The JobQueue over a jamflow-server's lease API (/v1/leases/..., docs/api.md): for workers on
// machines that must not open the SQLite file (compute nodes of a cluster). Short requests only;
// a server that does not answer (refused, timed out, 5xx) is QueueUnavailable, so the worker
// keeps computing and retries; 409 is a lost lease; any other refusal is an error naming the
// server's message.
#pragma once

#include <memory>
#include <string>

#include "job_queue.hpp"

namespace jamflow::worker {

// url: http://HOST:PORT (no path). token_file: empty, or a file whose trimmed content is the
// bearer token. Throws std::invalid_argument for a URL of another shape, std::runtime_error for
// an unreadable or empty token file. Contacts nothing yet.
std::unique_ptr<JobQueue> open_http_queue(const std::string& url, const std::string& token_file);

}  // namespace jamflow::worker
