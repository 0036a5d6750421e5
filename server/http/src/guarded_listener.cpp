// The poll thread, the two request pools and the deadline stream behind GuardedServer.
#include "guarded_listener.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

namespace jamflow::http {

namespace {

using Clock = std::chrono::steady_clock;

struct Connection {
  int fd = -1;
  std::string buffer;                                // bytes read, not yet handed to the parser
  Clock::time_point deadline;                        // when waiting for this connection ends
  std::optional<Clock::time_point> request_started;  // first byte of the current request
  int served = 0;
};

// What a handler tells its request thread (close_connection_after_response) and what the
// stream tells the handler (request_deadline_passed), for the request being served.
struct RequestThreadState {
  bool close_after_response = false;
  bool deadline_passed = false;
};
thread_local RequestThreadState t_request;

void close_socket(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

// A short answer written by the gate itself (no request thread involved), then the socket closed.
void answer_and_close(int fd, int status, const char* reason, const std::string& message) {
  const std::string body = "{\"error\":\"" + message + "\",\"field\":null}";
  const std::string text = "HTTP/1.1 " + std::to_string(status) + " " + reason +
                           "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
                           "\r\nConnection: close\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t sent = ::send(fd, text.data(), text.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  close_socket(fd);
}

// Waits until fd has `events`; false at the deadline, on a poll error, or (when watch_stop) once
// stopping is set. Polls in slices so a stop is noticed within 100 ms.
bool wait_for(int fd, short events, Clock::time_point deadline, const std::atomic<bool>* stopping) {
  while (true) {
    if (stopping && stopping->load()) return false;
    const auto remaining = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (remaining.count() <= 0) return false;
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(std::min<long long>(remaining.count(), 100)));
    if (rc > 0) return true;
    if (rc < 0 && errno != EINTR) return false;
  }
}

// Whether wait_for gave up on `deadline` (it counts whole milliseconds).
bool deadline_reached(Clock::time_point deadline) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count() <= 0;
}

std::pair<std::string, int> numeric_address(const sockaddr_storage& address, socklen_t length) {
  char host[NI_MAXHOST] = {};
  char service[NI_MAXSERV] = {};
  if (::getnameinfo(reinterpret_cast<const sockaddr*>(&address), length, host, sizeof host, service, sizeof service,
                    NI_NUMERICHOST | NI_NUMERICSERV) != 0) {
    return {"", 0};
  }
  return {host, std::atoi(service)};
}

// The stream cpp-httplib's parser reads one request from: first the bytes the gate already
// read, then the socket, all before one deadline (which, with a minimum rate, moves on by a
// second for every min_rate bytes read); writes bounded by the write timeout.
class DeadlineStream : public httplib::Stream {
 public:
  DeadlineStream(int fd, std::string prefix, Clock::time_point read_deadline, std::chrono::milliseconds write_timeout,
                 const std::atomic<bool>& stopping, std::size_t min_rate)
      : m_fd(fd), m_prefix(std::move(prefix)), m_read_deadline(read_deadline), m_write_timeout(write_timeout),
        m_stopping(stopping), m_min_rate(min_rate) {}

  bool is_readable() const override {
    if (m_offset < m_prefix.size() || wait_for(m_fd, POLLIN, m_read_deadline, &m_stopping)) return true;
    if (deadline_reached(m_read_deadline)) t_request.deadline_passed = true;
    return false;
  }
  bool is_writable() const override { return wait_for(m_fd, POLLOUT, write_deadline(), nullptr); }

  ssize_t read(char* ptr, size_t size) override {
    if (m_offset < m_prefix.size()) {
      const std::size_t n = std::min(size, m_prefix.size() - m_offset);
      std::memcpy(ptr, m_prefix.data() + m_offset, n);
      m_offset += n;
      return static_cast<ssize_t>(n);
    }
    while (true) {
      if (!wait_for(m_fd, POLLIN, m_read_deadline, &m_stopping)) {
        if (deadline_reached(m_read_deadline)) t_request.deadline_passed = true;
        m_failed = true;
        return -1;
      }
      const ssize_t n = ::recv(m_fd, ptr, size, MSG_DONTWAIT);
      if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      if (n <= 0) m_failed = true;
      if (n > 0 && m_min_rate > 0) {
        m_read_deadline += std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(static_cast<double>(n) / static_cast<double>(m_min_rate)));
      }
      return n;
    }
  }

  ssize_t write(const char* ptr, size_t size) override {
    std::size_t done = 0;
    while (done < size) {
      if (!wait_for(m_fd, POLLOUT, write_deadline(), nullptr)) {
        m_failed = true;
        return -1;
      }
      const ssize_t n = ::send(m_fd, ptr + done, size - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      if (n < 0) {
        m_failed = true;
        return -1;
      }
      done += static_cast<std::size_t>(n);
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getpeername(m_fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      std::tie(ip, port) = numeric_address(address, length);
    }
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getsockname(m_fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
      std::tie(ip, port) = numeric_address(address, length);
    }
  }
  socket_t socket() const override { return m_fd; }

  bool failed() const { return m_failed; }
  // Bytes the gate read past this request (a pipelined next request).
  std::string leftover() const { return m_prefix.substr(std::min(m_offset, m_prefix.size())); }

 private:
  Clock::time_point write_deadline() const {
    if (!m_write_deadline) m_write_deadline = Clock::now() + m_write_timeout;
    return *m_write_deadline;
  }

  int m_fd;
  std::string m_prefix;
  std::size_t m_offset = 0;
  Clock::time_point m_read_deadline;
  std::chrono::milliseconds m_write_timeout;
  mutable std::optional<Clock::time_point> m_write_deadline;
  const std::atomic<bool>& m_stopping;
  std::size_t m_min_rate;
  bool m_failed = false;
};

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// What the gate does with a connection after looking at the bytes it holds.
enum class Verdict { wait, general, reserved, upload, too_large };

// cpp-httplib runs one TaskQueue per listen; this one hands each accepted socket straight to
// the gate (enqueue runs on the accept thread) and stops the gate when listening ends.
class GateQueue : public httplib::TaskQueue {
 public:
  explicit GateQueue(std::function<void()> on_shutdown) : m_on_shutdown(std::move(on_shutdown)) {}
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override { m_on_shutdown(); }

 private:
  std::function<void()> m_on_shutdown;
};

}  // namespace

class GuardedServer::Gate {
 public:
  Gate(GuardedServer& server, const ListenerLimits& limits) : m_server(server), m_limits(limits) {
    if (::pipe2(m_wake, O_NONBLOCK | O_CLOEXEC) != 0) {
      throw std::runtime_error(std::string("cannot create the listener's wake pipe: ") + std::strerror(errno));
    }
    m_poller = std::thread([this] { poll_loop(); });
    for (int i = 0; i < std::max(1, limits.request_threads); ++i) {
      m_threads.emplace_back([this] { request_loop(m_general); });
    }
    for (int i = 0; i < std::max(1, limits.reserved_threads); ++i) {
      m_threads.emplace_back([this] { request_loop(m_reserved); });
    }
    for (int i = 0; i < std::max(1, limits.upload_threads); ++i) {
      m_threads.emplace_back([this] { request_loop(m_uploads); });
    }
  }
  ~Gate() { stop(); }
  Gate(const Gate&) = delete;
  Gate& operator=(const Gate&) = delete;

  void admit(int fd) {
    if (m_stopping.load() || m_open.load() >= m_limits.max_connections) {
      answer_and_close(fd, 503, "Service Unavailable",
                       m_stopping.load() ? "the server is stopping" : "too many open connections, retry later");
      return;
    }
    ++m_open;
    Connection connection;
    connection.fd = fd;
    connection.deadline = Clock::now() + m_limits.keep_alive;
    watch(std::move(connection));
  }

  // Ends the poll thread and the request threads: waiting connections are closed at once,
  // requests still reading their body fail within 100 ms, handlers already running finish and
  // write their answer (bounded by the write timeout).
  void stop() {
    if (m_stopped.exchange(true)) return;
    m_stopping = true;
    wake();
    {
      const std::lock_guard lock(m_mutex);
      for (Pool* pool : {&m_general, &m_reserved, &m_uploads}) pool->ready_cv.notify_all();
    }
    if (m_poller.joinable()) m_poller.join();
    for (std::thread& thread : m_threads) thread.join();
    const std::lock_guard lock(m_mutex);
    for (Connection& connection : m_incoming) close_socket(connection.fd);
    m_incoming.clear();
    for (auto* ready : {&m_general.ready, &m_reserved.ready, &m_uploads.ready}) {
      for (Connection& connection : *ready) close_socket(connection.fd);
      ready->clear();
    }
    ::close(m_wake[0]);
    ::close(m_wake[1]);
  }

 private:
  struct Pool {
    std::deque<Connection> ready;
    std::condition_variable ready_cv;
  };

  void wake() {
    const char byte = 1;
    [[maybe_unused]] const ssize_t n = ::write(m_wake[1], &byte, 1);
  }

  void watch(Connection connection) {
    {
      const std::lock_guard lock(m_mutex);
      m_incoming.push_back(std::move(connection));
    }
    wake();
  }

  void release(int fd) {
    close_socket(fd);
    --m_open;
  }

  Verdict examine(Connection& connection) const {
    std::string& buffer = connection.buffer;
    // Empty lines before a request line are allowed (RFC 9112 section 2.2).
    std::size_t skip = 0;
    while (skip < buffer.size() && (buffer[skip] == '\r' || buffer[skip] == '\n')) ++skip;
    if (skip > 0) buffer.erase(0, skip);
    if (buffer.empty()) return Verdict::wait;
    const std::size_t blank = buffer.find("\r\n\r\n");
    if (blank == std::string::npos)
      return buffer.size() > m_limits.max_header_bytes ? Verdict::too_large : Verdict::wait;
    const std::size_t header_end = blank + 4;
    if (header_end > m_limits.max_header_bytes) return Verdict::too_large;
    const std::string_view head(buffer.data(), header_end);
    // Request line: METHOD SP target SP version.
    const std::size_t line_end = head.find("\r\n");
    const std::string_view line = head.substr(0, line_end);
    const std::size_t sp1 = line.find(' ');
    std::string_view path;
    const std::string_view method = line.substr(0, sp1);
    if (sp1 != std::string_view::npos) {
      const std::size_t sp2 = line.find(' ', sp1 + 1);
      path = line.substr(sp1 + 1, sp2 == std::string_view::npos ? std::string_view::npos : sp2 - sp1 - 1);
      path = path.substr(0, path.find('?'));
    }
    // A small body with a Content-Length is read here too, so that no slow body holds a thread.
    std::optional<std::size_t> content_length;
    bool chunked = false;
    std::size_t at = line_end + 2;
    while (at < header_end - 2) {
      const std::size_t next = head.find("\r\n", at);
      const std::string_view field = head.substr(at, next - at);
      at = next + 2;
      const std::size_t colon = field.find(':');
      if (colon == std::string_view::npos) continue;
      const std::string name = lower(field.substr(0, colon));
      std::string_view value = field.substr(colon + 1);
      while (!value.empty() && (value.front() == ' ' || value.front() == '\t')) value.remove_prefix(1);
      if (name == "transfer-encoding") chunked = true;
      if (name == "content-length" && !value.empty() && value.size() < 18 &&
          value.find_first_not_of("0123456789 \t") == std::string_view::npos) {
        content_length = static_cast<std::size_t>(std::stoull(std::string(value)));
      }
    }
    if (!chunked && content_length && *content_length <= m_limits.max_buffered_body &&
        buffer.size() < header_end + *content_length) {
      return Verdict::wait;
    }
    if (m_limits.is_upload && m_limits.is_upload(method, path)) return Verdict::upload;
    const bool reserved = m_limits.is_reserved_path && m_limits.is_reserved_path(path);
    return reserved ? Verdict::reserved : Verdict::general;
  }

  void dispatch(Connection connection, Pool& pool) {
    const std::lock_guard lock(m_mutex);
    pool.ready.push_back(std::move(connection));
    pool.ready_cv.notify_one();
  }

  void poll_loop() {
    std::vector<Connection> watched;
    std::vector<pollfd> fds;
    std::vector<char> chunk(std::size_t{16} * 1024);
    while (!m_stopping.load()) {
      std::vector<Connection> incoming;
      {
        const std::lock_guard lock(m_mutex);
        incoming.swap(m_incoming);
      }
      for (Connection& connection : incoming) {
        // A connection handed back with a pipelined request already buffered may go on at once.
        const Verdict verdict = connection.buffer.empty() ? Verdict::wait : examine(connection);
        if (verdict == Verdict::general) {
          dispatch(std::move(connection), m_general);
        } else if (verdict == Verdict::reserved) {
          dispatch(std::move(connection), m_reserved);
        } else if (verdict == Verdict::upload) {
          dispatch(std::move(connection), m_uploads);
        } else {
          watched.push_back(std::move(connection));
        }
      }
      fds.assign(1, pollfd{m_wake[0], POLLIN, 0});
      auto next_deadline = Clock::now() + std::chrono::seconds(1);
      for (const Connection& connection : watched) {
        fds.push_back(pollfd{connection.fd, POLLIN, 0});
        next_deadline = std::min(next_deadline, connection.deadline);
      }
      const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next_deadline - Clock::now()).count();
      const int rc = ::poll(fds.data(), fds.size(), static_cast<int>(std::clamp<long long>(wait_ms, 0, 1000)));
      if (rc < 0 && errno != EINTR) continue;
      if (m_stopping.load()) break;
      if ((fds[0].revents & POLLIN) != 0) {
        char drain[256];
        while (::read(m_wake[0], drain, sizeof drain) > 0) {
        }
      }
      const auto now = Clock::now();
      std::vector<Connection> kept;
      for (std::size_t i = 0; i < watched.size(); ++i) {
        Connection& connection = watched[i];
        if ((fds[i + 1].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
          const ssize_t n = ::recv(connection.fd, chunk.data(), chunk.size(), MSG_DONTWAIT);
          if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) {
            release(connection.fd);
            continue;
          }
          if (n > 0) {
            if (!connection.request_started) {
              connection.request_started = now;
              connection.deadline = now + m_limits.request_deadline;
            }
            connection.buffer.append(chunk.data(), static_cast<std::size_t>(n));
          }
        }
        switch (examine(connection)) {
          case Verdict::general: dispatch(std::move(connection), m_general); break;
          case Verdict::reserved: dispatch(std::move(connection), m_reserved); break;
          case Verdict::upload: dispatch(std::move(connection), m_uploads); break;
          case Verdict::too_large:
            answer_and_close(connection.fd, 431, "Request Header Fields Too Large",
                             "the request line and headers exceed " + std::to_string(m_limits.max_header_bytes) +
                                 " bytes");
            --m_open;
            break;
          case Verdict::wait:
            if (now < connection.deadline) {
              kept.push_back(std::move(connection));
            } else if (connection.request_started) {
              answer_and_close(connection.fd, 408, "Request Timeout",
                               "the request was not complete within " +
                                   std::to_string(m_limits.request_deadline.count()) + " ms of its first byte");
              --m_open;
            } else {
              release(connection.fd);  // idle keep-alive connection
            }
            break;
        }
      }
      watched = std::move(kept);
    }
    for (Connection& connection : watched) release(connection.fd);
  }

  void request_loop(Pool& pool) {
    while (true) {
      Connection connection;
      {
        std::unique_lock lock(m_mutex);
        pool.ready_cv.wait(lock, [&] { return m_stopping.load() || !pool.ready.empty(); });
        if (m_stopping.load()) return;
        connection = std::move(pool.ready.front());
        pool.ready.pop_front();
      }
      const auto started = connection.request_started.value_or(Clock::now());
      DeadlineStream stream(connection.fd, std::move(connection.buffer), started + m_limits.request_deadline,
                            m_limits.write_timeout, m_stopping, &pool == &m_uploads ? m_limits.min_upload_rate : 0);
      const bool last = connection.served + 1 >= m_limits.max_requests_per_connection;
      bool closed = false;
      bool ok = false;
      t_request = RequestThreadState{};
      try {
        ok = m_server.serve_one(stream, last, closed);
      } catch (...) {
        ok = false;  // the handlers catch everything; this is the parser failing
      }
      if (!ok || closed || last || stream.failed() || t_request.close_after_response || m_stopping.load()) {
        release(connection.fd);
        continue;
      }
      connection.buffer = stream.leftover();
      connection.served += 1;
      const auto now = Clock::now();
      if (connection.buffer.empty()) {
        connection.request_started.reset();
        connection.deadline = now + m_limits.keep_alive;
      } else {
        connection.request_started = now;
        connection.deadline = now + m_limits.request_deadline;
      }
      watch(std::move(connection));
    }
  }

  GuardedServer& m_server;
  const ListenerLimits m_limits;
  int m_wake[2] = {-1, -1};
  std::mutex m_mutex;
  std::vector<Connection> m_incoming;
  Pool m_general, m_reserved, m_uploads;
  std::atomic<bool> m_stopping{false};
  std::atomic<bool> m_stopped{false};
  std::atomic<std::size_t> m_open{0};
  std::thread m_poller;
  std::vector<std::thread> m_threads;
};

void close_connection_after_response() { t_request.close_after_response = true; }
bool request_deadline_passed() { return t_request.deadline_passed; }

std::string BoundAddress::url() const {
  return "http://" + (ipv6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

GuardedServer::GuardedServer(ListenerLimits limits) : m_limits(std::move(limits)) {
  // SO_REUSEADDR only: a restart may bind over TIME_WAIT connections, but a port another
  // process listens on stays its own (no SO_REUSEPORT).
  set_keep_alive_max_count(static_cast<std::size_t>(std::max(1, m_limits.max_requests_per_connection)));
  set_keep_alive_timeout(
      std::max<time_t>(1, std::chrono::duration_cast<std::chrono::seconds>(m_limits.keep_alive).count()));
  set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  new_task_queue = [this]() -> httplib::TaskQueue* {
    if (m_gate) m_gate->stop();
    m_gate = std::make_shared<Gate>(*this, m_limits);
    std::shared_ptr<Gate> gate = m_gate;
    return new GateQueue([gate] { gate->stop(); });
  };
}

GuardedServer::~GuardedServer() {
  if (m_gate) m_gate->stop();
}

bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (m_gate) {
    m_gate->admit(sock);
  } else {
    close_socket(sock);
  }
  return true;
}

bool GuardedServer::serve_one(httplib::Stream& stream, bool close_connection, bool& connection_closed) {
  return process_request(stream, close_connection, connection_closed, nullptr);
}

void GuardedServer::widen_accept_backlog() {
  const socket_t sock = svr_sock_.load();
  if (sock != INVALID_SOCKET) ::listen(sock, SOMAXCONN);  // failing leaves cpp-httplib's backlog
}

std::optional<BoundAddress> GuardedServer::bound_address() const {
  const socket_t sock = svr_sock_.load();
  if (sock == INVALID_SOCKET) return std::nullopt;
  sockaddr_storage address{};
  socklen_t length = sizeof address;
  if (::getsockname(sock, reinterpret_cast<sockaddr*>(&address), &length) != 0) return std::nullopt;
  BoundAddress out;
  std::tie(out.host, out.port) = numeric_address(address, length);
  if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address).sin6_addr;
    out.ipv6 = !IN6_IS_ADDR_V4MAPPED(&v6);
    out.loopback = IN6_IS_ADDR_LOOPBACK(&v6) || (IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127);
  } else if (address.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(address).sin_addr;
    out.loopback = (ntohl(v4.s_addr) >> 24) == 127;
  }
  return out;
}

}  // namespace jamflow::http
