// Test support: a real jamflow-server process on loopback, and raw sockets that talk to it the
// way a slow or hostile client would. Every wait here is bounded.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace jamflow_test {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

inline std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// One jamflow-server process. The destructor sends SIGTERM, then SIGKILL after 5 s.
class ServerProcess {
 public:
  ServerProcess(const fs::path& dir, std::vector<std::string> args, const std::string& exe = JAMFLOW_SERVER_EXE)
      : m_out(dir / ("server" + std::to_string(s_count) + ".out")),
        m_err(dir / ("server" + std::to_string(s_count) + ".err")) {
    ++s_count;
    m_pid = ::fork();
    if (m_pid == 0) {
      const int out = ::open(m_out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = ::open(m_err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out, STDOUT_FILENO);
      ::dup2(err, STDERR_FILENO);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(exe.c_str()));
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~ServerProcess() {
    if (m_pid > 0 && !m_status) {
      ::kill(m_pid, SIGTERM);
      if (!wait_exit(5.0)) {
        ::kill(m_pid, SIGKILL);
        wait_exit(5.0);
      }
    }
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Waits for the "listening on http://HOST:PORT" line; the port, or 0 when the process exited
  // or said nothing within `seconds`.
  int wait_listening(double seconds = 10.0) {
    const auto start = Clock::now();
    const std::regex line(R"(listening on http://(\[[^\]]*\]|[^:/\s]*):(\d+))");
    while (seconds_since(start) < seconds) {
      std::smatch m;
      const std::string out = stdout_text();
      if (std::regex_search(out, m, line)) {
        m_url_host = m[1];
        return std::stoi(m[2]);
      }
      if (exited()) return 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return 0;
  }
  // True once the process ended (reaps it); its status in exit_status().
  bool exited() {
    if (m_status) return true;
    int status = 0;
    if (::waitpid(m_pid, &status, WNOHANG) == m_pid) m_status = status;
    return m_status.has_value();
  }
  bool wait_exit(double seconds) {
    const auto start = Clock::now();
    while (seconds_since(start) < seconds) {
      if (exited()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return exited();
  }
  int exit_code() const { return m_status && WIFEXITED(*m_status) ? WEXITSTATUS(*m_status) : -1; }
  void signal(int number) const { ::kill(m_pid, number); }
  pid_t pid() const { return m_pid; }
  std::string stdout_text() const { return read_file(m_out); }
  std::string stderr_text() const { return read_file(m_err); }
  const std::string& url_host() const { return m_url_host; }
  // The resident set size (VmRSS of /proc/PID/status) in bytes; 0 when it cannot be read.
  std::size_t rss_bytes() const {
    std::ifstream status("/proc/" + std::to_string(m_pid) + "/status");
    std::string line;
    while (std::getline(status, line)) {
      if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6)) * 1024;  // "VmRSS:   1234 kB"
    }
    return 0;
  }

 private:
  static inline int s_count = 0;
  fs::path m_out, m_err;
  pid_t m_pid = -1;
  std::optional<int> m_status;
  std::string m_url_host;
};

// A connected loopback TCP socket (closed by the destructor).
class RawSocket {
 public:
  explicit RawSocket(int port) {
    m_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(m_fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
      ::close(m_fd);
      m_fd = -1;
    }
  }
  ~RawSocket() {
    if (m_fd >= 0) ::close(m_fd);
  }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;
  bool ok() const { return m_fd >= 0; }
  bool send(const std::string& text) const {
    return ::send(m_fd, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
  }
  // Sends all of `text` unless the peer stops taking it for `seconds` or the connection fails;
  // the bytes sent.
  std::size_t send_within(const std::string& text, double seconds) const {
    std::size_t done = 0;
    const auto start = Clock::now();
    while (done < text.size() && seconds_since(start) < seconds) {
      pollfd p{m_fd, POLLOUT, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      if ((p.revents & (POLLERR | POLLHUP)) != 0) break;
      const ssize_t n = ::send(m_fd, text.data() + done, text.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    return done;
  }
  // Ends the sending half (the server reads end of file: the end of a body without a length).
  void finish_sending() const { ::shutdown(m_fd, SHUT_WR); }
  // Reads until the peer closes or `seconds` pass.
  std::string read_all(double seconds) const {
    std::string text;
    const auto start = Clock::now();
    char buffer[4096];
    while (seconds_since(start) < seconds) {
      pollfd p{m_fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::recv(m_fd, buffer, sizeof buffer, 0);
      if (n <= 0) break;
      text.append(buffer, static_cast<std::size_t>(n));
    }
    return text;
  }

 private:
  int m_fd = -1;
};

// One request on its own connection ("Connection: close" added); the raw answer.
inline std::string raw_request(int port, const std::string& head, const std::string& body = "", double seconds = 5.0) {
  RawSocket socket(port);
  if (!socket.ok()) return {};
  std::string text = head;
  if (!body.empty()) text += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  text += "Connection: close\r\n\r\n" + body;
  socket.send(text);
  return socket.read_all(seconds);
}

// The status code of a raw answer ("HTTP/1.1 201 Created" -> 201); 0 when there is none.
inline int status_of(const std::string& answer) {
  if (answer.rfind("HTTP/1.", 0) != 0 || answer.size() < 12) return 0;
  return std::atoi(answer.c_str() + 9);
}

}  // namespace jamflow_test
