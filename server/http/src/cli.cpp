// The jamflow-server command line: options, SIGTERM/SIGINT, serve until stopped.
#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>

#include "jamflow/http/server.hpp"

namespace jamflow::http {

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int signal_number) { g_stop_signal = signal_number; }

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

std::string read_token(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the token file " + path);
  std::stringstream text;
  text << in.rdbuf();
  std::string token = text.str();
  const auto first = token.find_first_not_of(" \t\r\n");
  const auto last = token.find_last_not_of(" \t\r\n");
  if (first == std::string::npos) throw std::runtime_error("the token file " + path + " is empty");
  return token.substr(first, last - first + 1);
}

}  // namespace

int run(int argc, char** argv) {
  CLI::App app{"jamflow-server: the HTTP API over the jamflow job store (docs/api.md)"};
  ServerOptions options;
  std::string token_file;
  int poll_ms = 1000;
  app.add_option("--db", options.db_path, "SQLite job store file (created if missing)")->required();
  app.add_option("--data", options.data_dir, "data folder shared with the workers (created if missing)")->required();
  app.add_option("--bind", options.bind, "address to listen on")->capture_default_str();
  app.add_option("--port", options.port, "port (0 picks a free one)")->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--token-file", token_file, "file holding the bearer token mutating requests need");
  app.add_option("--max-jobs-per-sweep", options.max_jobs_per_sweep, "largest sweep accepted, in jobs")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{10'000'000}));
  app.add_option("--search-poll-ms", poll_ms, "how often the fc_search driver looks for new results")
      ->capture_default_str()
      ->check(CLI::Range(10, 600'000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.search_poll = std::chrono::milliseconds(poll_ms);
  try {
    if (!token_file.empty()) options.token = read_token(token_file);
    ApiServer server(options);
    int port = options.port;
    if (port == 0) {
      port = server.bind_to_any_port();
      if (port < 0) throw std::runtime_error("cannot bind " + options.bind + " on any port");
    } else if (!server.bind_to_port()) {
      throw std::runtime_error("cannot bind " + options.bind + ":" + std::to_string(port));
    }
    install_stop_handlers();
    std::atomic<bool> done{false};
    // The signal handler only sets a flag; this thread turns it into a clean stop.
    std::thread watcher([&] {
      while (!done.load()) {
        if (g_stop_signal != 0) {
          server.stop();
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
    std::cout << "jamflow-server listening on http://" << options.bind << ":" << port << std::endl;
    const bool ok = server.listen_after_bind();
    done = true;
    watcher.join();
    if (g_stop_signal != 0) {
      std::cout << "jamflow-server stopped by signal " << g_stop_signal << std::endl;
      return 0;
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "jamflow-server: " << e.what() << std::endl;
    return 1;
  }
}

}  // namespace jamflow::http
