// Every failure of the CLI is one line on stderr and a non-zero exit: an unreachable server,
// each 4xx and 5xx the API uses, an answer that is not JSON, bad arguments. The server side is
// an in-process cpp-httplib server on an ephemeral port that answers with canned statuses.
#include <gtest/gtest.h>

#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "api_client.hpp"
#include "cli.hpp"

namespace jamflow::client {
namespace {

struct Outcome {
  int code = 0;
  std::string out;
  std::string err;
};

Outcome run_cli(std::vector<std::string> args) {
  // The caller's environment must not choose the server or the token for these tests.
  ::unsetenv("JAMFLOW_TOKEN_FILE");
  args.insert(args.begin(), "jamflow");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  std::ostringstream out;
  std::ostringstream err;
  const int code = run(static_cast<int>(argv.size()), argv.data(), out, err);
  return {code, out.str(), err.str()};
}

// One line, starting "jamflow: ", lower-case after the prefix, nothing on stdout.
void expect_one_line_failure(const Outcome& o, int code) {
  EXPECT_EQ(o.code, code) << o.err;
  EXPECT_EQ(o.out, "");
  ASSERT_FALSE(o.err.empty());
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  EXPECT_EQ(o.err.back(), '\n');
  EXPECT_EQ(o.err.rfind("jamflow: ", 0), 0U) << o.err;
  const char first = o.err.size() > 9 ? o.err[9] : ' ';
  EXPECT_FALSE(first >= 'A' && first <= 'Z') << o.err;
}

class StubServer : public ::testing::Test {
 protected:
  void SetUp() override {
    m_server.Get("/v1/sweeps/404/flux", [](const httplib::Request&, httplib::Response& res) {
      res.status = 404;
      res.set_content(R"({"error": "no sweep with id 404", "field": "id"})", "application/json");
    });
    m_server.Get("/v1/sweeps/409/collapse", [](const httplib::Request&, httplib::Response& res) {
      res.status = 409;
      res.set_content(R"({"error": "phi_c is unknown: no pressure fit\nand no query", "field": "phi_c"})",
                      "application/json");
    });
    m_server.Get("/v1/sweeps/500/fc", [](const httplib::Request&, httplib::Response& res) {
      res.status = 500;
      res.set_content(R"({"error": "internal: something broke", "field": null})", "application/json");
    });
    m_server.Get("/v1/sweeps/503/pressure", [](const httplib::Request&, httplib::Response& res) {
      res.status = 503;
      res.set_content("database busy\n", "text/plain");
    });
    m_server.Get("/v1/sweeps/7/flux", [](const httplib::Request&, httplib::Response& res) {
      res.set_content("<html>not json</html>", "text/html");
    });
    m_server.Post("/v1/sweeps", [](const httplib::Request& req, httplib::Response& res) {
      if (req.get_header_value("Authorization") != "Bearer s3cret") {
        res.status = 401;
        res.set_content(R"({"error": "missing or wrong bearer token", "field": "Authorization"})", "application/json");
        return;
      }
      res.status = 400;
      res.set_content(R"({"error": "phi0 must be in (0, 0.95], got 1.2", "field": "phi0[0]"})", "application/json");
    });
    m_server.Delete("/v1/sweeps/8", [](const httplib::Request&, httplib::Response& res) {
      res.set_content(R"({"id": 8, "cancelled": 3, "stopping": 1, "kept": 0})", "application/json");
    });
    m_port = m_server.bind_to_any_port("127.0.0.1");
    m_thread = std::thread([this] { m_server.listen_after_bind(); });
    // cpp-httplib 0.11 has no wait_until_ready().
    while (!m_server.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    m_url = "http://127.0.0.1:" + std::to_string(m_port);
    m_token = (std::filesystem::temp_directory_path() / ("jamflow_token_" + std::to_string(::getpid()))).string();
    std::ofstream(m_token) << "s3cret\n";
  }
  void TearDown() override {
    m_server.stop();
    m_thread.join();
    std::filesystem::remove(m_token);
  }

  httplib::Server m_server;
  std::thread m_thread;
  int m_port = 0;
  std::string m_url;
  std::string m_token;
};

TEST_F(StubServer, NotFoundIsOneLineWithTheServersMessage) {
  const auto o = run_cli({"--server", m_url, "flux", "404"});
  expect_one_line_failure(o, k_exit_refused);
  EXPECT_NE(o.err.find("404 not found"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("no sweep with id 404"), std::string::npos) << o.err;
}

TEST_F(StubServer, ConflictMessageWithANewlineStaysOneLine) {
  const auto o = run_cli({"--server", m_url, "collapse", "409"});
  expect_one_line_failure(o, k_exit_refused);
  EXPECT_NE(o.err.find("(field 'phi_c')"), std::string::npos) << o.err;
}

TEST_F(StubServer, ServerErrorsExitWithTheirOwnCode) {
  expect_one_line_failure(run_cli({"--server", m_url, "fc", "500"}), k_exit_server);
  expect_one_line_failure(run_cli({"--server", m_url, "pressure", "503"}), k_exit_server);
}

TEST_F(StubServer, AnAnswerThatIsNotJsonIsReported) {
  const auto o = run_cli({"--server", m_url, "flux", "7"});
  expect_one_line_failure(o, k_exit_server);
  EXPECT_NE(o.err.find("is not JSON"), std::string::npos) << o.err;
}

TEST_F(StubServer, UnknownPathIsANotFound) {
  expect_one_line_failure(run_cli({"--server", m_url, "status", "12"}), k_exit_refused);
}

TEST_F(StubServer, MissingTokenIsUnauthorizedAndTheTokenIsSent) {
  const std::vector<std::string> submit = {"submit", "--phi0", "1.2", "--H", "20", "--f", "0"};
  std::vector<std::string> args = {"--server", m_url};
  args.insert(args.end(), submit.begin(), submit.end());
  const auto without = run_cli(args);
  expect_one_line_failure(without, k_exit_refused);
  EXPECT_NE(without.err.find("401 unauthorized"), std::string::npos) << without.err;
  args.insert(args.begin(), {"--token-file", m_token});
  const auto with = run_cli(args);
  expect_one_line_failure(with, k_exit_refused);
  EXPECT_NE(with.err.find("(field 'phi0[0]')"), std::string::npos) << with.err;
}

TEST_F(StubServer, CancelPrintsWhatHappened) {
  const auto o = run_cli({"--server", m_url, "cancel", "8"});
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out, "sweep 8: 3 queued job(s) cancelled, 1 running job(s) stopping, 0 kept for other sweeps\n");
}

TEST(CliErrors, UnreachableServer) {
  // A port that was just free: bind, read the port, close.
  int port = 0;
  {
    httplib::Server probe;
    port = probe.bind_to_any_port("127.0.0.1");
  }
  const auto o = run_cli({"--server", "http://127.0.0.1:" + std::to_string(port), "--timeout", "2", "status"});
  expect_one_line_failure(o, k_exit_unreachable);
  EXPECT_NE(o.err.find("cannot reach the jamflow server"), std::string::npos) << o.err;
}

TEST(CliErrors, ServerFromTheEnvironment) {
  ::setenv("JAMFLOW_SERVER", "not-a-url", 1);
  const auto o = run_cli({"status"});
  ::unsetenv("JAMFLOW_SERVER");
  expect_one_line_failure(o, k_exit_usage);
  EXPECT_NE(o.err.find("invalid server address 'not-a-url'"), std::string::npos) << o.err;
}

TEST(CliErrors, UsageErrorsAreOneLine) {
  expect_one_line_failure(run_cli({}), k_exit_usage);
  expect_one_line_failure(run_cli({"frobnicate"}), k_exit_usage);
  expect_one_line_failure(run_cli({"flux"}), k_exit_usage);
  expect_one_line_failure(run_cli({"flux", "abc"}), k_exit_usage);
  expect_one_line_failure(run_cli({"flux", "-3"}), k_exit_usage);
  expect_one_line_failure(run_cli({"plot", "3", "bogus", "-o", "x.svg"}), k_exit_usage);
  expect_one_line_failure(run_cli({"submit", "--phi0", "0.85", "--H", "20"}), k_exit_usage);
  expect_one_line_failure(run_cli({"submit", "--phi0", "0.85", "--H", "20", "--f", "1:2"}), k_exit_usage);
  expect_one_line_failure(run_cli({"submit", "/no/such/sweep.json"}), k_exit_usage);
  expect_one_line_failure(run_cli({"--token-file", "/no/such/token", "status"}), k_exit_usage);
}

TEST(CliErrors, DryRunNeedsNoServer) {
  const auto o = run_cli(
      {"--server", "http://127.0.0.1:1", "submit", "--phi0", "0.85", "--H", "10,20", "--f", "0,1e-3", "--dry-run"});
  EXPECT_EQ(o.code, 0) << o.err;
  const auto request = nlohmann::json::parse(o.out);
  EXPECT_EQ(request["f"], nlohmann::json::parse("[0.0, 0.001]"));
}

}  // namespace
}  // namespace jamflow::client
