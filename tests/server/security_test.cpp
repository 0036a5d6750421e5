// Integration tests of docs/security.md against the real jamflow-server binary on loopback:
// a busy port, cross-site requests and DNS rebinding, accidental exposure, token files that are
// not files, slow clients and a bounded shutdown. Each test takes seconds.
//
// JAMFLOW_TEST_SERVER_EXE=/path/to/jamflow-server runs them against another build (to show that
// a finding reproduces on an old binary).
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include <atomic>
#include <cstdlib>
#include <iterator>
#include <memory>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "jamflow/hash.hpp"
#include "server_process.hpp"

namespace {

using namespace jamflow_test;
using nlohmann::json;

std::string server_exe() {
  const char* other = std::getenv("JAMFLOW_TEST_SERVER_EXE");
  return other && *other ? other : JAMFLOW_SERVER_EXE;
}

const std::string k_sweep = R"({"name":"t","phi0":[0.85],"H":[10],"f":[0,1e-3],"defaults":{"L":20}})";

std::string post_head(int port, const std::string& extra = "", const std::string& host = "") {
  return "POST /v1/sweeps HTTP/1.1\r\nHost: " + (host.empty() ? "127.0.0.1:" + std::to_string(port) : host) + "\r\n" +
         extra;
}

json body_of(const std::string& answer) {
  const auto start = answer.find("\r\n\r\n");
  if (start == std::string::npos) return json();
  return json::parse(answer.substr(start + 4), nullptr, false);
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    static int counter = 0;
    m_dir = fs::temp_directory_path() /
            ("jamflow_security_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override {
    m_servers.clear();
    std::error_code ec;
    fs::remove_all(m_dir, ec);
  }
  std::vector<std::string> args(const std::string& name, std::vector<std::string> more = {}) const {
    std::vector<std::string> out{"--db", (m_dir / (name + ".db")).string(), "--data",
                                 (m_dir / (name + "-data")).string()};
    if (std::find(more.begin(), more.end(), "--port") == more.end()) {
      out.emplace_back("--port");
      out.emplace_back("0");
    }
    out.insert(out.end(), more.begin(), more.end());
    return out;
  }
  ServerProcess& start(const std::string& name, std::vector<std::string> more = {}) {
    m_servers.push_back(std::make_unique<ServerProcess>(m_dir, args(name, std::move(more)), server_exe()));
    return *m_servers.back();
  }
  std::string token_file(const std::string& token, mode_t mode) const {
    const fs::path path = m_dir / ("token-" + std::to_string(mode));
    std::ofstream(path) << token << "\n";
    ::chmod(path.c_str(), mode);
    return path.string();
  }
  std::size_t sweep_count(int port) const {
    const json doc = body_of(raw_request(port, "GET /v1/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
    return doc.contains("sweeps") ? doc.at("sweeps").size() : 999;
  }

  fs::path m_dir;
  std::vector<std::unique_ptr<ServerProcess>> m_servers;
};

// Finding 1: a second server on a busy port used to start (SO_REUSEPORT) and take about half of
// the connections, tokenless.
TEST_F(Security, BusyPortRefusesASecondServer) {
  ServerProcess& first = start("first", {"--token-file", token_file("s3cret", 0600)});
  const int port = first.wait_listening();
  ASSERT_GT(port, 0) << first.stderr_text();
  ServerProcess& second = start("second", {"--port", std::to_string(port)});
  ASSERT_TRUE(second.wait_exit(5.0)) << "a second server started on busy port " << port;
  EXPECT_EQ(second.exit_code(), 1);
  EXPECT_NE(second.stderr_text().find("in use"), std::string::npos) << second.stderr_text();
  for (int i = 0; i < 20; ++i) {
    const std::string answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n"), k_sweep);
    EXPECT_EQ(status_of(answer), 401) << "POST " << i << " reached a tokenless server: " << answer;
  }
}

// Two servers on one store each drove every fc_search (and counted each other's workers as
// free). The second is refused, naming the first's pid; the lock dies with the first, even by
// kill -9, and a server started then serves the same store with what the first stored.
TEST_F(Security, ASecondServerOnTheSameStoreIsRefusedUntilTheFirstIsGone) {
  ServerProcess& first = start("store");
  const int port = first.wait_listening();
  ASSERT_GT(port, 0) << first.stderr_text();
  EXPECT_EQ(status_of(raw_request(port, post_head(port, "Content-Type: application/json\r\n"), k_sweep)), 201);
  ServerProcess& second = start("store");  // the same --db, another port
  ASSERT_TRUE(second.wait_exit(10.0)) << "a second server started on the same store";
  EXPECT_EQ(second.exit_code(), 1);
  const std::string refusal = second.stderr_text();
  EXPECT_NE(refusal.find("is locked by pid "), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("another --db"), std::string::npos) << refusal;
  EXPECT_EQ(sweep_count(port), 1u);  // the first one still serves, unharmed
  first.signal(SIGKILL);
  ASSERT_TRUE(first.wait_exit(5.0));
  ServerProcess& third = start("store");
  const int third_port = third.wait_listening();
  ASSERT_GT(third_port, 0) << third.stderr_text();
  EXPECT_EQ(sweep_count(third_port), 1u);
}

// Finding 2: a browser sends these without a preflight; they must not create anything.
TEST_F(Security, CrossSiteRequestsAndForeignHostsAreRefused) {
  ServerProcess& server = start("xsite");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string p = std::to_string(port);

  std::string answer = raw_request(port, post_head(port, "Content-Type: text/plain\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 415) << answer;
  EXPECT_EQ(body_of(answer).value("field", ""), "Content-Type");
  answer = raw_request(port, post_head(port), k_sweep);  // no Content-Type at all
  EXPECT_EQ(status_of(answer), 415) << answer;
  answer = raw_request(port, post_head(port, "Content-Type: application/x-www-form-urlencoded\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 415) << answer;

  answer =
      raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://evil.example\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  EXPECT_EQ(body_of(answer).value("field", ""), "Origin");
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: null\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  // Another local port is another origin.
  answer =
      raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://127.0.0.1:1\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;

  // DNS rebinding: the page's own name in Host, the server's address underneath.
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n", "evil.example:" + p), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  EXPECT_EQ(body_of(answer).value("field", ""), "Host");
  answer = raw_request(port, "GET /v1/sweeps HTTP/1.1\r\nHost: evil.example\r\n");
  EXPECT_EQ(status_of(answer), 403) << answer;
  // The finding's exact request: all three at once.
  answer = raw_request(
      port, post_head(port, "Content-Type: text/plain\r\nOrigin: http://evil.example\r\n", "evil.example"), k_sweep);
  EXPECT_NE(status_of(answer), 201) << answer;
  EXPECT_EQ(sweep_count(port), 0u) << "a refused request created a sweep";

  // What a user's own tools and pages send is accepted.
  answer = raw_request(
      port,
      post_head(port, "Content-Type: Application/JSON; charset=utf-8\r\nOrigin: http://localhost:" + p + "\r\n",
                "localhost:" + p),
      k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  answer = raw_request(port, "GET /healthz HTTP/1.1\r\nHost: [::1]:" + p + "\r\n");
  EXPECT_EQ(status_of(answer), 200) << answer;
  EXPECT_EQ(sweep_count(port), 1u);
  // A DELETE from a foreign page is refused too.
  answer =
      raw_request(port, "DELETE /v1/sweeps/1 HTTP/1.1\r\nHost: 127.0.0.1:" + p + "\r\nOrigin: http://evil.example\r\n");
  EXPECT_EQ(status_of(answer), 403) << answer;
}

TEST_F(Security, AllowHostAddsAName) {
  ServerProcess& server = start("allow", {"--allow-host", "jamflow.lab", "--allow-origin", "http://jamflow.lab:9999"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string p = std::to_string(port);
  std::string answer =
      raw_request(port, post_head(port, "Content-Type: application/json\r\n", "JAMFLOW.lab:" + p), k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://jamflow.lab:9999\r\n"),
                       k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n", "other.lab:" + p), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
}

// Finding 3: exposure by accident.
TEST_F(Security, NonLoopbackBindNeedsATokenOrAnExplicitOverride) {
  ServerProcess& refused = start("open", {"--bind", "0.0.0.0"});
  ASSERT_TRUE(refused.wait_exit(5.0)) << "listened on 0.0.0.0 without a token: " << refused.stdout_text();
  EXPECT_EQ(refused.exit_code(), 1);
  EXPECT_NE(refused.stderr_text().find("without a token"), std::string::npos) << refused.stderr_text();
  EXPECT_NE(refused.stderr_text().find("--allow-unauthenticated-remote"), std::string::npos);

  ServerProcess& overridden = start("override", {"--bind", "0.0.0.0", "--allow-unauthenticated-remote"});
  EXPECT_GT(overridden.wait_listening(), 0) << overridden.stderr_text();
  EXPECT_NE(overridden.stderr_text().find("warning"), std::string::npos) << overridden.stderr_text();

  ServerProcess& with_token = start("token", {"--bind", "0.0.0.0", "--token-file", token_file("tok", 0600)});
  EXPECT_GT(with_token.wait_listening(), 0) << with_token.stderr_text();
  EXPECT_EQ(with_token.stderr_text().find("warning"), std::string::npos) << with_token.stderr_text();
}

TEST_F(Security, TokenFileReadableByOthersIsWarnedAbout) {
  ServerProcess& server = start("shared", {"--token-file", token_file("tok", 0644)});
  EXPECT_GT(server.wait_listening(), 0) << server.stderr_text();
  const std::string err = server.stderr_text();
  EXPECT_NE(err.find("warning"), std::string::npos) << err;
  EXPECT_NE(err.find("readable by every user"), std::string::npos) << err;
  EXPECT_NE(err.find("chmod 600"), std::string::npos) << err;
}

// Finding 9: a FIFO hung start-up, a directory said "empty", /dev/zero aborted with bad_alloc.
TEST_F(Security, TokenFileMustBeARegularFile) {
  const fs::path fifo = m_dir / "token.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directories(m_dir / "token.dir");
  const std::vector<std::pair<std::string, std::string>> cases{
      {fifo.string(), "FIFO"}, {(m_dir / "token.dir").string(), "directory"}, {"/dev/zero", "character device"}};
  for (const auto& [path, kind] : cases) {
    ServerProcess& server = start("kind", {"--token-file", path});
    ASSERT_TRUE(server.wait_exit(3.0)) << path << ": start-up hangs";
    EXPECT_EQ(server.exit_code(), 1) << path;
    EXPECT_NE(server.stderr_text().find(kind), std::string::npos) << path << ": " << server.stderr_text();
    EXPECT_NE(server.stderr_text().find("regular file"), std::string::npos) << server.stderr_text();
  }
}

// Finding 9: RFC 7235 makes the scheme case-insensitive.
TEST_F(Security, BearerSchemeIsCaseInsensitive) {
  ServerProcess& server = start("bearer", {"--token-file", token_file("s3cret", 0600)});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  for (const std::string scheme : {"Bearer", "bearer", "BEARER"}) {
    const std::string answer = raw_request(
        port, post_head(port, "Content-Type: application/json\r\nAuthorization: " + scheme + " s3cret\r\n"), k_sweep);
    EXPECT_EQ(status_of(answer), 201) << scheme << ": " << answer;
  }
  const std::string wrong =
      raw_request(port, post_head(port, "Content-Type: application/json\r\nAuthorization: Basic s3cret\r\n"), k_sweep);
  EXPECT_EQ(status_of(wrong), 401) << wrong;
}

// Finding 9: --bind '' listened on [::1] and printed http://:PORT; --bind ::1 printed no brackets.
TEST_F(Security, BindAddressIsPrintedAsAUsableUrl) {
  ServerProcess& empty = start("empty", {"--bind", ""});
  ASSERT_TRUE(empty.wait_exit(5.0)) << "started with --bind '': " << empty.stdout_text();
  EXPECT_EQ(empty.exit_code(), 1);
  EXPECT_NE(empty.stderr_text().find("--bind"), std::string::npos) << empty.stderr_text();

  ServerProcess& v6 = start("v6", {"--bind", "::1"});
  const int port = v6.wait_listening();
  if (port == 0 && v6.stderr_text().find("cannot listen") != std::string::npos) GTEST_SKIP() << "no IPv6 loopback here";
  ASSERT_GT(port, 0) << v6.stderr_text();
  EXPECT_EQ(v6.url_host(), "[::1]") << v6.stdout_text();
}

// Sixteen connections that each send a header byte now and then.
class SlowClients {
 public:
  SlowClients(int port, int count, const std::string& opening, double interval_s) {
    for (int i = 0; i < count; ++i) {
      m_sockets.push_back(std::make_unique<RawSocket>(port));
      m_sockets.back()->send(opening);
    }
    m_thread = std::thread([this, interval_s] {
      while (!m_stop.load()) {
        for (auto& socket : m_sockets) socket->send("a");
        const auto until = Clock::now() + std::chrono::duration<double>(interval_s);
        while (!m_stop.load() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
  }
  ~SlowClients() {
    m_stop = true;
    m_thread.join();
  }
  bool all_connected() const {
    return std::all_of(m_sockets.begin(), m_sockets.end(), [](const auto& s) { return s->ok(); });
  }
  const RawSocket& socket(std::size_t i) const { return *m_sockets.at(i); }

 private:
  std::vector<std::unique_ptr<RawSocket>> m_sockets;
  std::atomic<bool> m_stop{false};
  std::thread m_thread;
};

// The time one request takes to be answered, and its status.
std::pair<int, double> timed(int port, const std::string& head) {
  const auto start = Clock::now();
  const std::string answer = raw_request(port, head, "", 3.0);
  return {status_of(answer), seconds_since(start)};
}

// Finding 4: sixteen slow clients kept /healthz from answering for 30 s.
TEST_F(Security, SixteenSlowClientsDoNotStallTheApi) {
  ServerProcess& server = start("slow");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const SlowClients headers(port, 16, "GET /v1/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ", 0.2);
  ASSERT_TRUE(headers.all_connected());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto [status, seconds] = timed(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 1.0) << "/healthz with 16 slow header senders connected";
  std::tie(status, seconds) = timed(port, "GET /v1/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 1.0) << "GET /v1/sweeps with 16 slow header senders connected";

  // Sixteen slow bodies too big to buffer hold every general request thread; health still answers.
  const std::string big_body_head = post_head(port, "Content-Type: application/json\r\nContent-Length: 500000\r\n\r\n");
  const SlowClients bodies(port, 16, big_body_head + "{\"name\":\"", 0.2);
  ASSERT_TRUE(bodies.all_connected());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::tie(status, seconds) = timed(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 1.0) << "/healthz with 16 slow bodies holding the request threads";

  // Shutdown is bounded although 32 slow clients are connected.
  const auto stop = Clock::now();
  server.signal(SIGTERM);
  ASSERT_TRUE(server.wait_exit(3.0)) << "SIGTERM with slow clients connected did not stop the server in 3 s";
  EXPECT_LT(seconds_since(stop), 2.0);
  EXPECT_EQ(server.exit_code(), 0);
}

// Finding 4: the read timeout restarted with every byte, so a slow client was never cut off.
TEST_F(Security, AWholeRequestHasOneDeadline) {
  ServerProcess& server = start("deadline", {"--request-deadline-ms", "1000"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const auto start_time = Clock::now();
  const SlowClients slow(port, 1, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ", 0.1);
  const std::string answer = slow.socket(0).read_all(4.0);
  const double seconds = seconds_since(start_time);
  EXPECT_EQ(status_of(answer), 408) << answer;
  EXPECT_GT(seconds, 0.9);
  EXPECT_LT(seconds, 2.0) << "a byte every 100 ms kept the request open past its 1 s deadline";
}

// Finding 6: deleting the database under a running server left /healthz at 200 and took new
// sweeps (201) into the unlinked file, lost at restart.
TEST_F(Security, DeletedDatabaseIsUnhealthyAndTakesNoWrites) {
  ServerProcess& server = start("gone");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  std::string answer = raw_request(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  ASSERT_EQ(status_of(answer), 200) << answer;
  fs::remove(m_dir / "gone.db");
  answer = raw_request(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status_of(answer), 503) << answer;
  EXPECT_EQ(body_of(answer).value("status", ""), "unhealthy") << answer;
  EXPECT_NE(answer.find("was deleted"), std::string::npos) << answer;
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 503) << "a sweep went into the deleted file: " << answer;
  EXPECT_FALSE(fs::exists(m_dir / "gone.db"));
}

// --max-connections is the listener's cap on open connections, idle ones included (a worker
// that keeps its connection alive holds one), and the server raises its open-files limit to hold
// that many: started with a soft limit of 128, it still takes 120 idle connections and answers
// the next one 503 (without the raise, accept() fails past about 100 and the 121st hangs).
TEST_F(Security, MaxConnectionsIsTheCapOnOpenConnectionsAndTheServerCanHoldThem) {
  ServerProcess& refused = start("few", {"--max-connections", "8"});
  ASSERT_TRUE(refused.wait_exit(5.0));
  EXPECT_NE(refused.exit_code(), 0);
  EXPECT_NE(refused.stderr_text().find("--max-connections"), std::string::npos) << refused.stderr_text();

  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  if (saved.rlim_max != RLIM_INFINITY && saved.rlim_max < 512) GTEST_SKIP() << "hard open-files limit below 512";
  rlimit low = saved;
  low.rlim_cur = 128;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  // Forked with the low limit. The held connections send half a request, so they stay open for
  // the request deadline (30 s) rather than the 5 s idle limit, however slowly a loaded machine
  // accepts 120 connections.
  ServerProcess& server = start("many", {"--max-connections", "120", "--request-deadline-ms", "30000"});
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  std::vector<std::unique_ptr<RawSocket>> held;
  for (int i = 0; i < 120; ++i) {
    held.push_back(std::make_unique<RawSocket>(port));
    ASSERT_TRUE(held.back()->ok()) << "connection " << i;
    ASSERT_TRUE(held.back()->send("GET /healthz HTTP/1.1\r\n"));
  }
  const std::string answer = raw_request(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n", "", 10.0);
  EXPECT_EQ(status_of(answer), 503) << "the 121st connection: " << answer;
  EXPECT_NE(answer.find("too many open connections"), std::string::npos) << answer;
  ASSERT_TRUE(held.back()->send("Host: 127.0.0.1\r\nConnection: close\r\n\r\n"));
  EXPECT_EQ(status_of(held.back()->read_all(10.0)), 200) << "the 120th connection was not served";
}

// Finding 5: there was no total cap on queued jobs: any number of sweeps went in.
TEST_F(Security, QueueCapRefusesASweepThatWouldPassItWithRetryAfter) {
  ServerProcess& server = start("cap", {"--max-queued-jobs", "3"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string json_head = post_head(port, "Content-Type: application/json\r\n");
  std::string answer = raw_request(port, json_head, k_sweep);  // 2 jobs
  ASSERT_EQ(status_of(answer), 201) << answer;
  const std::string other = R"({"name":"u","phi0":[0.85],"H":[10],"f":[2e-3,3e-3],"defaults":{"L":20}})";
  answer = raw_request(port, json_head, other);  // 2 more: 4 > 3
  EXPECT_EQ(status_of(answer), 429) << answer;
  EXPECT_NE(answer.find("Retry-After: "), std::string::npos) << answer;
  const std::string message = body_of(answer).value("error", "");
  EXPECT_NE(message.find("--max-queued-jobs"), std::string::npos) << answer;
  EXPECT_NE(message.find("nothing was stored"), std::string::npos) << answer;
  EXPECT_EQ(sweep_count(port), 1u) << "a refused sweep was stored";
  // The same sweep again queues nothing new: accepted.
  answer = raw_request(port, json_head, k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  EXPECT_EQ(body_of(answer).value("reused", -1), 2) << answer;
  // One more job fits.
  answer = raw_request(port, json_head, R"({"name":"v","phi0":[0.85],"H":[10],"f":[2e-3],"defaults":{"L":20}})");
  EXPECT_EQ(status_of(answer), 201) << answer;
}

// Finding 5: one 100,000-job submission held the store for 12 s, so /healthz waited behind it.
// Now the jobs go in by chunks with the store free between them: a request sent during a
// 5000-job submission sees part of its jobs written, never all or nothing. They are written
// cancelled (in no sweep: nothing a worker claims, issue 32 finding 4) and queued with the sweep.
TEST_F(Security, BigSubmissionLetsOtherRequestsInBetweenItsChunks) {
  ServerProcess& server = start("big");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string big =
      R"({"name":"big","phi0":[0.85],"H":[10],"f_range":{"min":1e-5,"max":1e-2,"count":5000},"defaults":{"L":20}})";
  std::atomic<bool> submitted{false};
  std::string answer;
  std::thread submit([&] {
    answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n"), big, 120.0);
    submitted = true;
  });
  std::set<long long> seen;  // written (cancelled) counts /metrics reported while the submission ran
  long long claimable = 0;   // the most queued jobs seen meanwhile
  while (!submitted.load()) {
    const std::string metrics = raw_request(port, "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\n");
    const std::string key = "jamflow_jobs{state=\"cancelled\"} ", queued = "jamflow_jobs{state=\"queued\"} ";
    const auto at = metrics.find(key);
    const auto queued_at = metrics.find(queued);
    if (at == std::string::npos || queued_at == std::string::npos || submitted.load()) continue;
    seen.insert(std::atoll(metrics.c_str() + at + key.size()));
    const long long now_queued = std::atoll(metrics.c_str() + queued_at + queued.size());
    if (now_queued < 5000) claimable = std::max(claimable, now_queued);
  }
  submit.join();
  ASSERT_EQ(status_of(answer), 201) << answer;
  EXPECT_EQ(body_of(answer).value("jobs", 0), 5000) << answer;
  const bool partial = std::any_of(seen.begin(), seen.end(), [](long long n) { return n > 0 && n < 5000; });
  std::string counts;
  for (long long n : seen) counts += " " + std::to_string(n);
  EXPECT_TRUE(partial) << "no request got in while the jobs were written; written counts seen:" << counts;
  EXPECT_EQ(claimable, 0) << "jobs were queued before their sweep was whole";
  EXPECT_EQ(sweep_count(port), 1u);
}

// The lease API's 64 MiB payload maximum applied to every route; now only its state uploads
// take big bodies, the rest keep the general cap (1 MiB), refused before the body is read.
TEST_F(Security, OnlyLeaseStateUploadsTakeBigBodies) {
  ServerProcess& server = start("payload", {"--request-deadline-ms", "2000"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  // The length is declared, no byte of the body sent: the answer must not wait for it. The two
  // routes that read and drop up to 4 MiB (so that a client reads its 413) refuse above that.
  const std::vector<std::pair<std::string, std::string>> cases{
      {"/v1/leases/claim", "2097152"}, {"/v1/continuum", "5242880"}, {"/v1/sweeps", "5242880"}};
  for (const auto& [path, length] : cases) {
    const std::string answer = raw_request(port,
                                           "POST " + path +
                                               " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                                               "Content-Length: " +
                                               length + "\r\n",
                                           "", 4.0);
    EXPECT_EQ(status_of(answer), 413) << path << ": " << answer;
  }
  // A chunked body has no length to check: routes that do not count their body refuse it.
  const std::string chunked =
      raw_request(port,
                  "POST /v1/leases/claim HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  "Transfer-Encoding: chunked\r\n",
                  "", 4.0);
  EXPECT_EQ(status_of(chunked), 411) << chunked;
}

// POST /v1/continuum read req.body, past the streamed body cap: a chunked body of any size.
TEST_F(Security, ContinuumBodyIsCappedAsItArrives) {
  ServerProcess& server = start("continuum");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  RawSocket socket(port);
  ASSERT_TRUE(socket.ok());
  socket.send("POST /v1/continuum HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n");
  const std::string chunk(std::size_t{64} * 1024, ' ');
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  for (int i = 0; i < 24; ++i) socket.send(size + chunk + "\r\n");  // 1.5 MiB of blanks
  socket.send("0\r\n\r\n");
  const std::string answer = socket.read_all(10.0);
  EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 400);
}

// ---- issue 32: the lease API's state uploads, preparations, claims and results ----

// The "field" of an error answer; empty when it has none (or null).
std::string field_of(const std::string& answer) {
  const json body = body_of(answer);
  return body.is_object() && body.contains("field") && body["field"].is_string() ? body["field"].get<std::string>()
                                                                                 : "";
}

struct TestLease {
  std::int64_t worker_id = 0;
  std::int64_t job_id = 0;
  std::string token, hash, family_hash;
  std::string job() const { return std::to_string(job_id); }
};

std::string lease_post(int port, const std::string& path, const json& body, const std::string& extra = "") {
  return raw_request(
      port, "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n" + extra, body.dump());
}

std::int64_t register_worker(int port) {
  const json answer = body_of(lease_post(port, "/v1/leases/workers", {{"host", "test"}, {"pid", 1}}));
  return answer.value("worker_id", std::int64_t{0});
}

// Claims a job for `worker_id` (registered when 0); nullopt when none was leased.
std::optional<TestLease> lease_a_job(int port, std::int64_t worker_id = 0) {
  TestLease lease;
  lease.worker_id = worker_id != 0 ? worker_id : register_worker(port);
  const json answer =
      body_of(lease_post(port, "/v1/leases/claim", {{"worker_id", lease.worker_id}, {"lease_seconds", 120}}));
  if (!answer.contains("lease") || !answer["lease"].is_object()) return std::nullopt;
  lease.job_id = answer["lease"]["job_id"];
  lease.token = answer["lease"]["token"];
  lease.hash = answer["lease"]["hash"];
  lease.family_hash = answer["lease"]["family_hash"];
  return lease;
}

bool submit_sweep(int port) {
  return status_of(raw_request(port, post_head(port, "Content-Type: application/json\r\n"), k_sweep)) == 201;
}

// The head of a state upload, up to and including the blank line.
std::string state_put_head(const std::string& path, const std::string& hash, const std::string& framing) {
  return "PUT " + path +
         " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/octet-stream\r\nX-Content-Hash: " + hash + "\r\n" +
         framing + "Connection: close\r\n\r\n";
}

std::string chunk_of(const std::string& bytes) {
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", bytes.size());
  return size + bytes + "\r\n";
}

// The server's largest resident set size while `work` runs (sampled every 10 ms).
template <class Work> std::size_t peak_rss_during(const ServerProcess& server, Work work) {
  std::atomic<bool> done{false};
  std::atomic<std::size_t> peak{server.rss_bytes()};
  std::thread sampler([&] {
    while (!done.load()) {
      peak = std::max(peak.load(), server.rss_bytes());
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  work();
  done = true;
  sampler.join();
  return std::max(peak.load(), server.rss_bytes());
}

// Files in the data folder whose name is not `keep` (temporary files left behind).
std::vector<std::string> strays(const fs::path& folder, const std::string& keep) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.path().filename() != keep) out.push_back(entry.path().filename().string());
  }
  return out;
}

constexpr std::size_t k_mib = std::size_t{1} << 20;

// Issue 32 finding 1: a chunked (or unsized) state upload was read whole into memory before
// its lease was looked at: with a made-up token 1.17 GB were taken in 10 s (RSS 2 GiB), and a
// 400 MiB one got its 409 only at the end. Now the token is checked before a byte of the body is
// read, and a body is capped at 64 MiB as it arrives and written to disk as it comes.
TEST_F(Security, StreamedStateUploadIsFencedFirstCappedAsItArrivesAndKeptOnDisk) {
  ServerProcess& server = start("chunked");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease);
  const fs::path data = m_dir / "chunked-data";
  const std::string route = "/v1/leases/" + lease->job() + "/checkpoint?token=";
  const std::string any_hash(32, '0');

  // A made-up token: refused with no byte of the body sent, chunked or without a length.
  for (const std::string framing : {"Transfer-Encoding: chunked\r\n", ""}) {
    RawSocket socket(port);
    ASSERT_TRUE(socket.ok());
    const auto start_time = Clock::now();
    socket.send(state_put_head(route + "made-up", any_hash, framing));
    const std::string answer = socket.read_all(3.0);
    EXPECT_EQ(status_of(answer), 409) << "framing '" << framing << "': " << answer;
    EXPECT_EQ(field_of(answer), "token") << answer;
    EXPECT_LT(seconds_since(start_time), 2.0) << "the refusal waited for the body";
  }

  // The right token and 320 MiB of zeros: cut off past 64 MiB, nothing kept, memory flat.
  const std::string zeros(k_mib, '\0');
  const std::string zero_chunk = chunk_of(zeros);
  std::size_t sent = 0;
  const std::size_t over_cap_peak = peak_rss_during(server, [&] {
    RawSocket socket(port);
    ASSERT_TRUE(socket.ok());
    socket.send(state_put_head(route + lease->token, any_hash, "Transfer-Encoding: chunked\r\n"));
    for (int i = 0; i < 320; ++i) {
      const std::size_t n = socket.send_within(zero_chunk, 5.0);
      sent += n;
      if (n < zero_chunk.size()) break;
    }
  });
  EXPECT_LT(sent, 100 * k_mib) << "the server kept reading past the 64 MiB cap";
  EXPECT_LT(over_cap_peak, 100 * k_mib) << "server RSS while 320 MiB were sent chunked";
  EXPECT_FALSE(fs::exists(data / (lease->hash + ".ckpt")));
  EXPECT_EQ(strays(data, ""), std::vector<std::string>{}) << "the refused upload left files behind";

  // Under the cap: 60 MiB chunked, stored on disk as it arrives (memory stays flat).
  const std::size_t size = 60 * k_mib;
  const std::string hash = jamflow::hash128_hex(std::string(size, '\0'));
  std::string answer;
  const std::size_t under_cap_peak = peak_rss_during(server, [&] {
    RawSocket socket(port);
    ASSERT_TRUE(socket.ok());
    socket.send(state_put_head(route + lease->token, hash, "Transfer-Encoding: chunked\r\n"));
    for (std::size_t i = 0; i < size / k_mib; ++i) ASSERT_EQ(socket.send_within(zero_chunk, 5.0), zero_chunk.size());
    socket.send("0\r\n\r\n");
    answer = socket.read_all(10.0);
  });
  EXPECT_EQ(status_of(answer), 200) << answer.substr(0, 400);
  EXPECT_LT(under_cap_peak, 100 * k_mib) << "server RSS while a 60 MiB state was uploaded";
  std::error_code ec;
  EXPECT_EQ(fs::file_size(data / (lease->hash + ".ckpt"), ec), size);
  EXPECT_EQ(strays(data, lease->hash + ".ckpt"), std::vector<std::string>{});
  std::cout << "server RSS: " << over_cap_peak / k_mib << " MiB at most while 320 MiB were sent (" << sent / k_mib
            << " MiB taken), " << under_cap_peak / k_mib << " MiB while 60 MiB were stored\n";
}

// Issue 32 finding 5: every server thread wrote a state through the same temporary name
// (path.tmp.<pid>): 8 parallel PUTs of one 60 MiB checkpoint gave four 500 "cannot rename onto".
TEST_F(Security, ParallelUploadsOfOneStateEachUseATemporaryFileOfTheirOwn) {
  ServerProcess& server = start("parallel");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease);
  std::string bytes(24 * k_mib, '\0');
  for (std::size_t i = 0; i < bytes.size(); i += 4096) bytes[i] = static_cast<char>(i / 4096);
  const std::string head = "PUT /v1/leases/" + lease->job() + "/checkpoint?token=" + lease->token +
                           " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/octet-stream\r\n"
                           "X-Content-Hash: " +
                           jamflow::hash128_hex(bytes) + "\r\n";
  std::vector<std::string> answers(8);
  std::vector<std::thread> threads;
  for (auto& answer : answers) threads.emplace_back([&] { answer = raw_request(port, head, bytes, 20.0); });
  for (auto& thread : threads) thread.join();
  for (const auto& answer : answers) EXPECT_EQ(status_of(answer), 200) << answer.substr(0, 400);
  const fs::path data = m_dir / "parallel-data";
  std::error_code ec;
  EXPECT_EQ(fs::file_size(data / (lease->hash + ".ckpt"), ec), bytes.size());
  EXPECT_EQ(read_file(data / (lease->hash + ".ckpt")) == bytes, true);
  EXPECT_EQ(strays(data, lease->hash + ".ckpt"), std::vector<std::string>{});
}

// Issue 32 finding 3: two trickled state uploads held both reserved threads, and /healthz
// waited 9.5 s for them. State uploads now have threads of their own.
TEST_F(Security, TrickledStateUploadsDoNotHoldTheHealthAndLeaseThreads) {
  ServerProcess& server = start("trickle");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto first = lease_a_job(port);
  ASSERT_TRUE(first);
  const auto second = lease_a_job(port, first->worker_id);
  ASSERT_TRUE(second);
  const std::string framing = "Content-Length: 1048576\r\n";
  RawSocket a(port), b(port);
  ASSERT_TRUE(a.ok() && b.ok());
  a.send(state_put_head("/v1/leases/" + first->job() + "/checkpoint?token=" + first->token, std::string(32, '0'),
                        framing));
  b.send(state_put_head("/v1/leases/" + second->job() + "/checkpoint?token=" + second->token, std::string(32, '0'),
                        framing));
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    const std::string bytes(100, 'x');
    while (!stop.load()) {
      a.send(bytes);
      b.send(bytes);
      for (int i = 0; i < 50 && !stop.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  auto [status, seconds] = timed(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 1.0) << "/healthz with two trickled state uploads connected";
  std::tie(status, seconds) = timed(port, "GET /v1/leases/backlog HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 1.0) << "a lease call with two trickled state uploads connected";
  stop = true;
  trickle.join();
}

// Issue 32 finding 3: a state had the fixed request deadline however big it was, so a 64 MiB
// one could not finish on a link slower than about 6.7 MB/s. The deadline of a state upload now
// grows with the bytes it has sent (a minimum rate); one slower than that is still cut off.
TEST_F(Security, AStateUploadsDeadlineFollowsItsProgress) {
  ServerProcess& server = start("rate", {"--request-deadline-ms", "1000"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease);
  const std::string route = "/v1/leases/" + lease->job() + "/checkpoint?token=" + lease->token;
  // 6 MiB at about 3 MiB/s: 2 s, twice the 1 s deadline.
  const std::string bytes(6 * k_mib, 'p');
  RawSocket paced(port);
  ASSERT_TRUE(paced.ok());
  paced.send(
      state_put_head(route, jamflow::hash128_hex(bytes), "Content-Length: " + std::to_string(bytes.size()) + "\r\n"));
  const auto start_time = Clock::now();
  const std::size_t slice = std::size_t{64} * 1024;
  for (std::size_t at = 0; at < bytes.size(); at += slice) {
    ASSERT_EQ(paced.send_within(bytes.substr(at, slice), 5.0), slice);
    const auto due = start_time + std::chrono::duration<double>(static_cast<double>(at + slice) / (3.0 * k_mib));
    std::this_thread::sleep_until(due);
  }
  const std::string answer = paced.read_all(5.0);
  EXPECT_EQ(status_of(answer), 200) << "after " << seconds_since(start_time) << " s: " << answer.substr(0, 400);
  EXPECT_GT(seconds_since(start_time), 1.5);

  // 100 bytes every 100 ms is far below the minimum rate: cut off near the deadline.
  RawSocket slow(port);
  ASSERT_TRUE(slow.ok());
  const auto slow_start = Clock::now();
  slow.send(state_put_head(route, std::string(32, '0'), "Content-Length: 1048576\r\n"));
  std::string refusal;
  while (seconds_since(slow_start) < 5.0 && refusal.empty()) {
    slow.send_within(std::string(100, 's'), 0.1);
    refusal = slow.read_all(0.1);
  }
  EXPECT_EQ(status_of(refusal), 408) << refusal;
  EXPECT_LT(seconds_since(slow_start), 2.5) << "a trickle held a state upload open past its deadline";
}

// Issue 32 finding 6: a data folder that cannot take the file (full, read-only, gone) answered
// 500, which reads as a bug of the server; it is a fault of the machine: 503 (507 when full),
// which the worker takes as "the queue is unavailable" (it keeps running and tries again at its
// next checkpoint). A data folder replaced by a file is the fault a test can cause as root.
TEST_F(Security, AnUnwritableDataFolderIsAnEnvironmentFaultNotABug) {
  ServerProcess& server = start("unwritable");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease);
  const fs::path data = m_dir / "unwritable-data";
  fs::remove_all(data);
  std::ofstream(data) << "not a folder\n";
  const std::string bytes = "checkpoint bytes";
  const std::string answer =
      raw_request(port,
                  "PUT /v1/leases/" + lease->job() + "/checkpoint?token=" + lease->token +
                      " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/octet-stream\r\nX-Content-Hash: " +
                      jamflow::hash128_hex(bytes) + "\r\n",
                  bytes);
  EXPECT_EQ(status_of(answer), 503) << answer;
  const std::string message = body_of(answer).value("error", "");
  EXPECT_NE(message.find(data.string()), std::string::npos) << "the answer names the data folder: " << message;
  EXPECT_NE(message.find("ot a directory"), std::string::npos) << message;  // strerror(ENOTDIR)
}

// Issue 32 finding 9: a worker whose family claim answered busy published a prepared state
// anyway, another worker id overwrote a published one, and anyone could make the server forget
// one. Publishing needs the family's lock; forgetting needs a lease on a job of the family.
TEST_F(Security, PreparedStatesAreFencedOnTheFamilyLock) {
  ServerProcess& server = start("fenced");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto holder = lease_a_job(port);
  const auto other = lease_a_job(port);
  ASSERT_TRUE(holder && other);
  ASSERT_EQ(holder->family_hash, other->family_hash) << "k_sweep's two jobs share one preparation";
  const std::string family = "/v1/leases/families/" + holder->family_hash;
  const auto claim = [&](const TestLease& lease) {
    return body_of(lease_post(port, family + "/claim",
                              {{"job_id", lease.job_id},
                               {"token", lease.token},
                               {"worker_id", lease.worker_id},
                               {"lock_seconds", 60}}))
        .value("turn", "");
  };
  ASSERT_EQ(claim(*holder), "yours");
  ASSERT_EQ(claim(*other), "busy");
  const auto publish = [&](const TestLease& lease, const std::string& bytes) {
    return raw_request(port,
                       "PUT " + family + "/prepared?job_id=" + lease.job() + "&token=" + lease.token +
                           "&worker_id=" + std::to_string(lease.worker_id) +
                           "&particle_steps=10 HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                           "Content-Type: application/octet-stream\r\nX-Content-Hash: " +
                           jamflow::hash128_hex(bytes) + "\r\n",
                       bytes);
  };
  const std::string prepared = m_dir / "fenced-data" / ("prepared-" + holder->family_hash + ".ckpt");
  std::string answer = publish(*other, "the busy worker's state");
  EXPECT_EQ(status_of(answer), 409) << "a worker told busy published: " << answer;
  EXPECT_EQ(field_of(answer), "worker_id") << answer;
  EXPECT_FALSE(fs::exists(prepared));
  answer = publish(*holder, "the holder's state");
  EXPECT_EQ(status_of(answer), 200) << answer;
  EXPECT_EQ(read_file(prepared), "the holder's state");
  answer = publish(*other, "another worker's state");
  EXPECT_EQ(status_of(answer), 409) << "a published state was overwritten: " << answer;
  EXPECT_EQ(read_file(prepared), "the holder's state");
  // Forgetting needs a lease on a job of the family.
  answer = lease_post(port, family + "/forget", json::object());
  EXPECT_EQ(status_of(answer), 400) << "forget without a lease: " << answer;
  answer = lease_post(port, family + "/forget", {{"job_id", other->job_id}, {"token", "made-up"}});
  EXPECT_EQ(status_of(answer), 409) << answer;
  EXPECT_TRUE(fs::exists(prepared));
  answer = lease_post(port, family + "/forget", {{"job_id", other->job_id}, {"token", other->token}});
  EXPECT_EQ(status_of(answer), 200) << answer;
  EXPECT_FALSE(fs::exists(prepared));
  EXPECT_EQ(claim(*other), "yours") << "once forgotten, the next asker prepares";
}

// Issue 32 finding 10: a claim naming a worker that was never registered answered 500 (the
// jobs' owner column's foreign key), as did a family claim.
TEST_F(Security, ClaimsNamingAnUnknownWorkerAreRefusedNamingTheField) {
  ServerProcess& server = start("unknown");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  std::string answer = lease_post(port, "/v1/leases/claim", {{"worker_id", 999}, {"lease_seconds", 30}});
  EXPECT_EQ(status_of(answer), 404) << answer;
  EXPECT_EQ(field_of(answer), "worker_id") << answer;
  EXPECT_NE(body_of(answer).value("error", "").find("POST /v1/leases/workers"), std::string::npos) << answer;
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease) << "the refused claim took no job";
  answer = lease_post(port, "/v1/leases/families/" + lease->family_hash + "/claim",
                      {{"job_id", lease->job_id}, {"token", lease->token}, {"worker_id", 999}, {"lock_seconds", 30}});
  EXPECT_EQ(status_of(answer), 404) << answer;
  EXPECT_EQ(field_of(answer), "worker_id") << answer;
}

// Issue 32 finding 12: the lease routes compared "Bearer " case-sensitively, after the request
// guard had taken any case (RFC 7235: the scheme is case-insensitive).
TEST_F(Security, LeaseRoutesTakeTheBearerSchemeInAnyCase) {
  ServerProcess& server = start("lease-bearer", {"--token-file", token_file("s3cret", 0600)});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  for (const std::string scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    const std::string answer = raw_request(
        port, "GET /v1/leases/backlog HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + scheme + " s3cret\r\n");
    EXPECT_EQ(status_of(answer), 200) << scheme << ": " << answer;
    const std::string post =
        lease_post(port, "/v1/leases/workers", {{"host", "h"}, {"pid", 1}}, "Authorization: " + scheme + " s3cret\r\n");
    EXPECT_EQ(status_of(post), 201) << scheme << ": " << post;
  }
  const std::string wrong =
      raw_request(port, "GET /v1/leases/backlog HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Basic s3cret\r\n");
  EXPECT_EQ(status_of(wrong), 401) << wrong;
}

// A result that the schema (schema/result.schema.json) accepts.
json valid_result() {
  return json::parse(R"({"status": "flowing", "stop_reason": "steady", "N": 100, "phi0": 0.85, "Q": 0.5,
    "Q_err": 0.01, "plate_pressure": 1.5, "virial_pressure": 1.4, "force_balance": 0.001,
    "velocity_profile": {"z": [0.5, 1.5], "u": [0.1, 0.2]}, "packing_profile": {"z": [0.5, 1.5], "phi": [0.8, 0.8]},
    "stress_profile": {"z": [0.5, 1.5]}, "steps": 1000, "sim_time": 10.0, "wall_seconds": 0.5,
    "particle_steps": 100000, "particle_steps_per_s": 200000.0, "provenance": {"version": "1.0", "seed": 1},
    "scene": {"phi0": 0.85, "H": 10, "f": 0}})");
}

// Issue 32 finding 8: complete stored a result whose fields had the wrong type ("Q": "abc",
// markup in "status"); reads stayed 200 but the dashboard's job page threw and rendered empty.
TEST_F(Security, CompleteRefusesAResultTheSchemaRefusesNamingTheField) {
  ServerProcess& server = start("result");
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  ASSERT_TRUE(submit_sweep(port));
  const auto lease = lease_a_job(port);
  ASSERT_TRUE(lease);
  const std::string complete = "/v1/leases/" + lease->job() + "/complete";
  const std::vector<std::tuple<std::string, json, std::string>> cases{
      {"Q", "abc", "result.Q"},
      {"status", "<img src=x onerror=alert(1)>", "result.status"},
      {"N", 1.5, "result.N"},
      {"velocity_profile", {{"z", {1, "two"}}}, "result.velocity_profile.z[1]"},
      {"provenance", "v1", "result.provenance"},
  };
  for (const auto& [key, value, field] : cases) {
    json result = valid_result();
    result[key] = value;
    const std::string answer = lease_post(port, complete, {{"token", lease->token}, {"result", result}});
    EXPECT_EQ(status_of(answer), 422) << key << ": " << answer;
    EXPECT_EQ(field_of(answer), field) << answer;
  }
  json missing = valid_result();
  missing.erase("particle_steps");
  std::string answer = lease_post(port, complete, {{"token", lease->token}, {"result", missing}});
  EXPECT_EQ(status_of(answer), 422) << answer;
  EXPECT_EQ(field_of(answer), "result.particle_steps") << answer;
  const json job = body_of(raw_request(port, "GET /v1/jobs/" + lease->job() + " HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
  EXPECT_EQ(job.value("state", ""), "running") << "a refused result changed the job: " << job.dump();
  answer = lease_post(port, complete, {{"token", lease->token}, {"result", valid_result()}});
  EXPECT_EQ(status_of(answer), 200) << answer;
}

}  // namespace

namespace {

// CPU seconds (user + system) the process has used: /proc/<pid>/stat fields 14 and 15.
double cpu_seconds(pid_t pid) {
  const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  std::vector<std::string> values{std::istream_iterator<std::string>(fields), std::istream_iterator<std::string>()};
  if (values.size() < 13) return -1.0;
  return (std::stod(values[11]) + std::stod(values[12])) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// A metric of GET /metrics, e.g. jamflow_jobs{state="queued"}; -1 when absent.
long long metric(int port, const std::string& key) {
  const std::string text = raw_request(port, "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  const auto at = text.find("\n" + key + " ");
  return at == std::string::npos ? -1 : std::atoll(text.c_str() + at + key.size() + 2);
}

}  // namespace

// Issue 32, finding 2: with 1000 fc_search sweeps and no worker the idle server used 89 % of a
// core (every pass read every sweep once per search) and GET /v1/sweeps took 15.9 s. Now an
// idle pass reads nothing and the list is two queries. CPU time, not wall time, is compared: a
// loaded machine slows the server but cannot make it use more CPU.
TEST_F(Security, AThousandIdleSearchesLeaveTheServerIdleAndListInOneGo) {
  ServerProcess& server = start("searches", {"--search-poll-ms", "200"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string head = post_head(port, "Content-Type: application/json\r\n");
  constexpr int k_searches = 1000;
  for (int k = 0; k < k_searches; ++k) {
    json phi0 = json::array();
    for (int i = 0; i < 10; ++i) phi0.push_back(0.85 + 0.00001 * (10 * k + i));
    const json body = {{"name", "search " + std::to_string(k)},
                       {"phi0", phi0},
                       {"H", {10}},
                       {"fc_search", json::object()},
                       {"defaults", {{"L", 20}}}};
    const std::string answer = raw_request(port, head, body.dump(), 30.0);
    ASSERT_EQ(status_of(answer), 201) << k << ": " << answer;
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));  // a few passes after the last submission
  const double before = cpu_seconds(server.pid());
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const double used = cpu_seconds(server.pid()) - before;
  EXPECT_GE(before, 0.0);
  EXPECT_LT(used, 0.3) << "CPU seconds in 3 s of an idle server with " << k_searches << " searches";
  const auto start = Clock::now();
  const std::string answer = raw_request(port, "GET /v1/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\n", "", 60.0);
  const double seconds = seconds_since(start);
  ASSERT_EQ(status_of(answer), 200);
  EXPECT_EQ(body_of(answer).at("sweeps").size(), static_cast<std::size_t>(k_searches));
  EXPECT_LT(seconds, 3.0) << "GET /v1/sweeps of " << k_searches << " searches (15.9 s before the fix)";
  std::fprintf(stderr, "idle server with %d searches: %.2f CPU s in 3 s; GET /v1/sweeps %.3f s\n", k_searches, used,
               seconds);
}

// Issue 32, finding 4: on a full disk a refused submission had committed its first chunks'
// jobs, queued and in no sweep; once space was freed a worker ran them and no sweep showed
// them. A 20 MiB tmpfs is filled until a 3000-job sweep (three chunks) is refused with 507: no
// queued job may be outside a sweep, and after the next submission no job at all.
TEST_F(Security, ASubmissionRefusedOnAFullDiskLeavesNothingToClaim) {
  const fs::path disk = m_dir / "disk";
  fs::create_directories(disk);
  if (std::system(("mount -t tmpfs -o size=20m jamflow-test " + disk.string() + " 2> /dev/null").c_str()) != 0) {
    GTEST_SKIP() << "mounting a 20 MiB tmpfs needs root";
  }
  struct Unmount {
    fs::path path;
    ~Unmount() { [[maybe_unused]] const int status = std::system(("umount -l " + path.string()).c_str()); }
  } unmount{disk};
  m_servers.push_back(
      std::make_unique<ServerProcess>(m_dir,
                                      std::vector<std::string>{"--db", (disk / "jobs.db").string(), "--data",
                                                               (m_dir / "full-data").string(), "--port", "0"},
                                      server_exe()));
  ServerProcess& server = *m_servers.back();
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string head = post_head(port, "Content-Type: application/json\r\n");
  auto sweep = [](int k, int count) {
    return json{{"name", "full " + std::to_string(k)},
                {"phi0", {0.85}},
                {"H", {10 + k}},
                {"f_range", {{"min", 1e-5}, {"max", 1e-2}, {"count", count}}},
                {"defaults", {{"L", 20}}}}
        .dump();
  };
  ASSERT_EQ(status_of(raw_request(port, head, sweep(0, 10))), 201);
  struct statvfs room {};
  ASSERT_EQ(::statvfs(disk.c_str(), &room), 0);
  const long long free_bytes = static_cast<long long>(room.f_bavail) * static_cast<long long>(room.f_frsize);
  {
    std::ofstream filler(disk / "filler", std::ios::binary);
    const std::string block(1 << 20, 'x');
    for (long long left = free_bytes - (3LL << 20); left > 0; left -= static_cast<long long>(block.size())) {
      filler.write(block.data(), static_cast<std::streamsize>(std::min<long long>(left, block.size())));
    }
  }
  int refused = 0;
  for (int k = 1; k <= 20 && refused == 0; ++k) {
    const std::string answer = raw_request(port, head, sweep(k, 3000), 60.0);
    if (status_of(answer) == 507)
      refused = k;
    else
      ASSERT_EQ(status_of(answer), 201) << answer;
  }
  ASSERT_GT(refused, 0) << "the disk never filled";
  fs::remove(disk / "filler");
  auto sweeps_total = [&](const std::string& state) {
    long long total = 0;
    const std::string answer = raw_request(port, "GET /v1/sweeps HTTP/1.1\r\nHost: 127.0.0.1\r\n", "", 30.0);
    EXPECT_EQ(status_of(answer), 200) << answer.substr(0, 2000);
    const json listed = body_of(answer);  // kept: a range-for over a temporary's member dangles
    for (const auto& s : listed.at("sweeps")) {
      total += s.at("counts").at(state).get<long long>();
    }
    return total;
  };
  EXPECT_EQ(metric(port, "jamflow_jobs{state=\"queued\"}"), sweeps_total("queued"))
      << "queued jobs outside every sweep after refused submission " << refused;
  ASSERT_EQ(status_of(raw_request(port, head, sweep(99, 10))), 201);
  EXPECT_EQ(metric(port, "jamflow_jobs{state=\"cancelled\"}"), sweeps_total("cancelled"))
      << "the refused submission's jobs were not deleted by the next one";
  EXPECT_EQ(metric(port, "jamflow_jobs{state=\"queued\"}"), sweeps_total("queued"));
  server.signal(SIGTERM);
  server.wait_exit(5.0);
}
