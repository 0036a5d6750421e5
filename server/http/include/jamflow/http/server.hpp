// jamflow-server: the HTTP API (docs/api.md) over the job store and the analysis.
//
// One ApiServer owns one JobStore connection (shared by the request threads; the store
// serialises calls), the cpp-httplib server and the fc_search driver thread. Errors inside a
// request become JSON bodies {error, field} with the status docs/api.md lists; nothing escapes.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "jamflow/store/job_store.hpp"

namespace jamflow::http {

struct ServerOptions {
  std::string db_path;
  std::string data_dir;
  std::string bind = "127.0.0.1";
  int port = 8080;
  std::optional<std::string> token;  // when set, POST and DELETE need "Authorization: Bearer <token>"
  // Host header values accepted besides loopback names and the address a request arrived on,
  // and Origins accepted on mutating requests besides the server's own (docs/security.md).
  std::vector<std::string> allowed_hosts;
  std::vector<std::string> allowed_origins;
  std::int64_t max_jobs_per_sweep = 10000;
  // Jobs queued in the whole store, at most, once a submission is in; past it POST /v1/sweeps
  // answers 429 with Retry-After and writes nothing. 0: no cap.
  std::int64_t max_queued_jobs = 100000;
  std::size_t max_body_bytes = 1 << 20;
  // How often the fc_search driver looks at live searches; zero disables the thread (call
  // ApiServer::search_pass() instead).
  std::chrono::milliseconds search_poll{1000};
  int threads = 16;  // request threads
  // Idle read-only SQLite connections kept for the store's read methods (JobStore::open); 0
  // sends every read through the writer's connection, serialised with the writes.
  int read_connections = 16;
  int reserved_threads = 2;  // threads only /healthz and /v1/leases/... use
  // Connections open at once (idle keep-alive ones included; each is a file descriptor); more
  // are answered 503 and closed (docs/security.md).
  std::size_t max_connections = 256;
  // From a request's first byte to its last (headers and body); past it the answer is 408.
  std::chrono::milliseconds request_deadline{10000};
};

// The address a server actually listens on.
struct BoundAddress {
  std::string host;  // numeric, without brackets
  int port = 0;
  bool ipv6 = false;
  bool loopback = false;
  std::string url() const;  // "http://127.0.0.1:8080", "http://[::1]:8080"
};

class ApiServer {
 public:
  // Opens the store (creating the database and the data folder). Throws StoreError or
  // std::runtime_error when either cannot be opened.
  explicit ApiServer(ServerOptions options);
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  // Binds options.bind on a free port and returns it (-1 on failure).
  int bind_to_any_port();
  // Binds options.bind:options.port; false on failure.
  bool bind_to_port();
  // Serves until stop(); requests in flight finish before it returns.
  bool listen_after_bind();
  // Safe from any thread (not from a signal handler).
  void stop();
  bool is_running() const;
  // After a bind: the address and port bound; nullopt before.
  std::optional<BoundAddress> bound_address() const;

  // One pass of the fc_search driver now; returns how many jobs it submitted.
  std::int64_t search_pass();
  store::JobStore& job_store();

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

// Compares two secrets in time that depends only on their lengths.
bool constant_time_equal(std::string_view a, std::string_view b);

// The command line: jamflow-server --db FILE --data DIR [--bind ADDR] [--port N]
// [--token-file F] [--max-jobs-per-sweep N] [--max-queued-jobs N] [--search-poll-ms N]. Returns the exit status.
int run(int argc, char** argv);

}  // namespace jamflow::http
