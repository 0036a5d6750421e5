// The jamflow-server command line: options, exposure checks, SIGTERM/SIGINT, serve until stopped.
#include <sys/resource.h>

#include <atomic>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "jamflow/common/log.hpp"
#include "jamflow/common/stop_signal.hpp"
#include "jamflow/common/token_file.hpp"
#include "jamflow/http/server.hpp"

namespace jamflow::http {

namespace {

// Descriptors beyond the connections: the listening socket, the database and its -wal and -shm
// (writer and readers), checkpoint and upload files, the listener's wake pipe, stdio.
constexpr rlim_t k_descriptors_besides_connections = 128;

// Raises the soft open-files limit far enough for --max-connections (up to the hard limit);
// refuses to start when even the hard limit is too low, rather than failing accept() later.
void ensure_descriptors_for(std::size_t max_connections) {
  rlimit limit{};
  if (::getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t needed = static_cast<rlim_t>(max_connections) + k_descriptors_besides_connections;
  if (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur >= needed) return;
  if (limit.rlim_max != RLIM_INFINITY && limit.rlim_max < needed) {
    const rlim_t fits =
        limit.rlim_max > k_descriptors_besides_connections ? limit.rlim_max - k_descriptors_besides_connections : 0;
    throw std::runtime_error("--max-connections " + std::to_string(max_connections) + " needs " +
                             std::to_string(needed) + " open files, and this process may open at most " +
                             std::to_string(limit.rlim_max) + " (ulimit -Hn): raise that limit" +
                             (fits >= 16 ? " or lower --max-connections to at most " + std::to_string(fits) : ""));
  }
  limit.rlim_cur = needed;
  if (::setrlimit(RLIMIT_NOFILE, &limit) != 0) {
    throw std::runtime_error("cannot raise the open-files limit to " + std::to_string(needed) +
                             " for --max-connections " + std::to_string(max_connections));
  }
}

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{"jamflow-server: the HTTP API over the jamflow job store (docs/api.md, docs/security.md)"};
  ServerOptions options;
  std::string token_file;
  int poll_ms = 1000;
  int deadline_ms = static_cast<int>(options.request_deadline.count());
  bool allow_unauthenticated_remote = false;
  app.add_option("--db", options.db_path, "SQLite job store file (created if missing)")->required();
  app.add_option("--data", options.data_dir, "data folder shared with the workers (created if missing)")->required();
  app.add_option("--bind", options.bind, "address to listen on (an IP address or a host name)")->capture_default_str();
  app.add_option("--port", options.port, "port (0 picks a free one)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app.add_option("--token-file", token_file, "file holding the bearer token mutating requests need");
  app.add_flag("--allow-unauthenticated-remote", allow_unauthenticated_remote,
               "listen on a non-loopback address without --token-file (anyone who reaches it can submit and cancel)");
  app.add_option("--allow-host", options.allowed_hosts,
                 "a Host name clients may use besides loopback names and the listening address (repeatable)");
  app.add_option("--allow-origin", options.allowed_origins,
                 "an Origin (scheme://host[:port]) whose pages may send mutating requests (repeatable)");
  app.add_option("--max-jobs-per-sweep", options.max_jobs_per_sweep, "largest sweep accepted, in jobs")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{10'000'000}));
  app.add_option("--max-queued-jobs", options.max_queued_jobs,
                 "cap on jobs queued in the whole store; a sweep that would pass it is refused with 429 "
                 "(0: no cap)")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1'000'000'000}));
  app.add_option("--max-connections", options.max_connections,
                 "connections open at once, idle keep-alive ones included (a file descriptor each); more are "
                 "answered 503: at least the number of workers plus readers")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{16}, std::size_t{65536}));
  app.add_option("--search-poll-ms", poll_ms, "how often the fc_search driver looks for new results")
      ->capture_default_str()
      ->check(CLI::Range(10, 600'000));
  app.add_option("--request-deadline-ms", deadline_ms,
                 "time a client has to send one whole request (headers and body) from its first byte")
      ->capture_default_str()
      ->check(CLI::Range(100, 600'000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.search_poll = std::chrono::milliseconds(poll_ms);
  options.request_deadline = std::chrono::milliseconds(deadline_ms);
  try {
    if (options.bind.empty()) {
      throw std::runtime_error("--bind must be an IP address or a host name (127.0.0.1, ::1, 0.0.0.0, ...), got ''");
    }
    ensure_descriptors_for(options.max_connections);
    if (!token_file.empty()) {
      const common::TokenFile token = common::read_token_file(token_file);
      if (token.warning) common::log_warn("jamflow-server: warning: %s", token.warning->c_str());
      options.token = token.token;
    }
    ApiServer server(options);
    const std::string requested = options.bind + " port " + std::to_string(options.port);
    if (options.port == 0) {
      if (server.bind_to_any_port() < 0) throw std::runtime_error("cannot listen on " + options.bind + " on any port");
    } else if (!server.bind_to_port()) {
      throw std::runtime_error("cannot listen on " + requested +
                               ": the port is in use by another process, or the address is not one of this host's");
    }
    const std::optional<BoundAddress> bound = server.bound_address();
    if (!bound) throw std::runtime_error("cannot tell which address " + requested + " bound");
    if (!bound->loopback && !options.token) {
      if (!allow_unauthenticated_remote) {
        throw std::runtime_error(
            "refusing to listen on " + bound->url() +
            " without a token: anyone who can reach that address could submit and cancel sweeps. Give "
            "--token-file FILE, bind a loopback address (127.0.0.1), or pass --allow-unauthenticated-remote");
      }
      common::log_warn("jamflow-server: warning: listening on %s without a token (--allow-unauthenticated-remote): "
                       "anyone who can reach it can submit and cancel sweeps",
                       bound->url().c_str());
    }
    common::install_stop_handlers();
    std::atomic<bool> done{false};
    // The signal handler only sets a flag; this thread turns it into a clean stop.
    std::thread watcher([&] {
      while (!done.load()) {
        if (common::stop_requested()) {
          server.stop();
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
    std::cout << "jamflow-server listening on " << bound->url() << std::endl;
    const bool ok = server.listen_after_bind();
    done = true;
    watcher.join();
    if (common::stop_requested()) {
      std::cout << "jamflow-server stopped by signal " << common::stop_signal() << std::endl;
      return 0;
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    common::log_error("jamflow-server: %s", e.what());
    return 1;
  }
}

}  // namespace jamflow::http
