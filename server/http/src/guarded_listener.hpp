// The connection handling in front of cpp-httplib's request parser: slow clients cost no
// request thread, a whole request (headers and body) has one deadline, health and lease
// requests have threads of their own, and stop() returns within a bounded time.
//
// cpp-httplib 0.11 gives each connection a pool thread for its whole life and restarts its read
// timeout with every byte, so sixteen clients that send a byte every two seconds hold all sixteen
// threads. Here one poll thread holds every connection until its request's header block (and a
// small body, up to max_buffered_body) has arrived, then hands it to a request thread: the
// reserved pool for paths is_reserved_path() picks (/healthz, /v1/leases/...), the general pool
// for the rest, and a pool of its own for the state uploads is_upload() picks (PUT of a lease
// checkpoint or prepared state: up to 64 MiB, so neither health checks and lease calls nor the
// general routes wait behind them). A request not complete within request_deadline of its first
// byte is answered 408 and closed; a state upload's deadline grows by one second for every
// min_upload_rate bytes it has sent (a large state on a slow link finishes; a trickle does not).
// An idle keep-alive connection is closed after keep_alive.
//
// The socket is opened without SO_REUSEPORT (cpp-httplib's default sets it, which lets a second
// server bind a busy port and take half its connections): binding a busy port fails.
#pragma once

#include <httplib.h>

#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "jamflow/http/server.hpp"

namespace jamflow::http {

struct ListenerLimits {
  std::chrono::milliseconds request_deadline{10000};  // first byte to last byte of one request
  std::chrono::milliseconds keep_alive{5000};         // idle wait for a connection's next request
  std::chrono::milliseconds write_timeout{5000};      // to write one response
  int request_threads = 16;
  int reserved_threads = 2;
  int upload_threads = 4;
  std::size_t min_upload_rate =
      std::size_t{256} * 1024;  // bytes per second a state upload is allowed beyond its deadline
  std::size_t max_header_bytes = std::size_t{16} * 1024;
  std::size_t max_buffered_body = std::size_t{64} * 1024;  // bodies up to this size are read before dispatch
  std::size_t max_connections = 256;                       // open at once; more are answered 503 and closed
  int max_requests_per_connection = 100;
  std::function<bool(std::string_view path)> is_reserved_path;
  std::function<bool(std::string_view method, std::string_view path)> is_upload;
};

// For a handler running on a GuardedServer's request thread: close the connection once the
// response is written (a handler that refused a request without reading its body: the body's
// bytes must not be parsed as a next request).
void close_connection_after_response();
// True once the current request's read deadline has passed (its body came too slowly).
bool request_deadline_passed();

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(ListenerLimits limits);
  ~GuardedServer() override;
  GuardedServer(const GuardedServer&) = delete;
  GuardedServer& operator=(const GuardedServer&) = delete;

  // The address actually bound (after bind_to_port / bind_to_any_port); nullopt before.
  std::optional<BoundAddress> bound_address() const;
  // Raises the bound socket's accept backlog to SOMAXCONN (cpp-httplib 0.11 listens with 5: on a
  // loaded machine a burst of connections overflows it, and each dropped SYN costs the client a
  // 1 s retransmission). Linux takes a second listen() on a listening socket as the new backlog.
  void widen_accept_backlog();

  class Gate;

 private:
  bool process_and_close_socket(socket_t sock) override;
  friend class Gate;
  bool serve_one(httplib::Stream& stream, bool close_connection, bool& connection_closed);

  ListenerLimits m_limits;
  std::shared_ptr<Gate> m_gate;  // alive while listening
};

}  // namespace jamflow::http
