// One jamflow ApiServer in the test's own process, listening on a loopback port, on a fresh
// SQLite store in its own temporary folder. The constructor starts it; the destructor stops it,
// joins its thread and removes the folder (RAII: a failed assertion cannot leak either).
#pragma once

#include <unistd.h>

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>

#include "jamflow/http/server.hpp"

namespace jamflow::test {

class InProcessServer {
 public:
  // prefix names the temporary folder (<tmp>/<prefix>_<pid>_<n>); configure sets options beyond
  // the store's paths (token, search poll, limits) before the server opens the store.
  explicit InProcessServer(const std::string& prefix, const std::function<void(http::ServerOptions&)>& configure = {}) {
    static std::atomic<int> counter{0};
    m_dir = std::filesystem::temp_directory_path() /
            (prefix + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(m_dir);
    std::filesystem::create_directories(m_dir);
    http::ServerOptions options;
    options.db_path = (m_dir / "jobs.sqlite").string();
    options.data_dir = (m_dir / "data").string();
    if (configure) configure(options);
    m_server = std::make_unique<http::ApiServer>(options);
    m_port = m_server->bind_to_any_port();
    if (m_port <= 0) throw std::runtime_error("the in-process server could not bind a loopback port");
    m_thread = std::thread([this] { m_server->listen_after_bind(); });
    for (int i = 0; i < 500 && !m_server->is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (!m_server->is_running()) {
      stop();
      throw std::runtime_error("the in-process server did not start listening within 1 s");
    }
  }
  ~InProcessServer() {
    stop();
    std::error_code ignored;
    std::filesystem::remove_all(m_dir, ignored);
  }
  InProcessServer(const InProcessServer&) = delete;
  InProcessServer& operator=(const InProcessServer&) = delete;

  http::ApiServer& server() { return *m_server; }
  int port() const { return m_port; }
  const std::filesystem::path& dir() const { return m_dir; }
  httplib::Client client(int read_timeout_seconds = 30) const {
    httplib::Client c("127.0.0.1", m_port);
    c.set_read_timeout(read_timeout_seconds, 0);
    return c;
  }

 private:
  void stop() {
    if (m_server) m_server->stop();
    if (m_thread.joinable()) m_thread.join();
    m_server.reset();
  }

  std::filesystem::path m_dir;
  std::unique_ptr<http::ApiServer> m_server;
  std::thread m_thread;
  int m_port = 0;
};

}  // namespace jamflow::test
