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
  return "POST /v1/sweeps HTTP/1.1\r\nHost: " + (host.empty() ? "127.0.0.1:" + std::to_string(port) : host) +
         "\r\n" + extra;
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
    m_dir = fs::temp_directory_path() / ("jamflow_security_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(m_dir);
    fs::create_directories(m_dir);
  }
  void TearDown() override {
    m_servers.clear();
    std::error_code ec;
    fs::remove_all(m_dir, ec);
  }
  std::vector<std::string> args(const std::string& name, std::vector<std::string> more = {}) const {
    std::vector<std::string> out{"--db", (m_dir / (name + ".db")).string(), "--data", (m_dir / (name + "-data")).string()};
    if (std::find(more.begin(), more.end(), "--port") == more.end()) {
      out.push_back("--port");
      out.push_back("0");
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
    const std::string answer =
        raw_request(port, post_head(port, "Content-Type: application/json\r\n"), k_sweep);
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

  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://evil.example\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  EXPECT_EQ(body_of(answer).value("field", ""), "Origin");
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: null\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  // Another local port is another origin.
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://127.0.0.1:1\r\n"), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;

  // DNS rebinding: the page's own name in Host, the server's address underneath.
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n", "evil.example:" + p), k_sweep);
  EXPECT_EQ(status_of(answer), 403) << answer;
  EXPECT_EQ(body_of(answer).value("field", ""), "Host");
  answer = raw_request(port, "GET /v1/sweeps HTTP/1.1\r\nHost: evil.example\r\n");
  EXPECT_EQ(status_of(answer), 403) << answer;
  // The finding's exact request: all three at once.
  answer = raw_request(port, post_head(port, "Content-Type: text/plain\r\nOrigin: http://evil.example\r\n", "evil.example"),
                       k_sweep);
  EXPECT_NE(status_of(answer), 201) << answer;
  EXPECT_EQ(sweep_count(port), 0u) << "a refused request created a sweep";

  // What a user's own tools and pages send is accepted.
  answer = raw_request(port,
                       post_head(port, "Content-Type: Application/JSON; charset=utf-8\r\nOrigin: http://localhost:" + p + "\r\n",
                                 "localhost:" + p),
                       k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  answer = raw_request(port, "GET /healthz HTTP/1.1\r\nHost: [::1]:" + p + "\r\n");
  EXPECT_EQ(status_of(answer), 200) << answer;
  EXPECT_EQ(sweep_count(port), 1u);
  // A DELETE from a foreign page is refused too.
  answer = raw_request(port, "DELETE /v1/sweeps/1 HTTP/1.1\r\nHost: 127.0.0.1:" + p + "\r\nOrigin: http://evil.example\r\n");
  EXPECT_EQ(status_of(answer), 403) << answer;
}

TEST_F(Security, AllowHostAddsAName) {
  ServerProcess& server = start("allow", {"--allow-host", "jamflow.lab", "--allow-origin", "http://jamflow.lab:9999"});
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string p = std::to_string(port);
  std::string answer = raw_request(port, post_head(port, "Content-Type: application/json\r\n", "JAMFLOW.lab:" + p), k_sweep);
  EXPECT_EQ(status_of(answer), 201) << answer;
  answer = raw_request(port, post_head(port, "Content-Type: application/json\r\nOrigin: http://jamflow.lab:9999\r\n"), k_sweep);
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
    const std::string answer =
        raw_request(port, post_head(port, "Content-Type: application/json\r\nAuthorization: " + scheme + " s3cret\r\n"), k_sweep);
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
    const std::string answer = raw_request(
        port, "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              "Content-Length: " + length + "\r\n", "", 4.0);
    EXPECT_EQ(status_of(answer), 413) << path << ": " << answer;
  }
  // A chunked body has no length to check: routes that do not count their body refuse it.
  const std::string chunked = raw_request(
      port, "POST /v1/leases/claim HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            "Transfer-Encoding: chunked\r\n", "", 4.0);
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
  const std::string chunk(64 * 1024, ' ');
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  for (int i = 0; i < 24; ++i) socket.send(size + chunk + "\r\n");  // 1.5 MiB of blanks
  socket.send("0\r\n\r\n");
  const std::string answer = socket.read_all(10.0);
  EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 400);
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
    const json body = {{"name", "search " + std::to_string(k)}, {"phi0", phi0}, {"H", {10}}, {"fc_search", json::object()},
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
  m_servers.push_back(std::make_unique<ServerProcess>(
      m_dir, std::vector<std::string>{"--db", (disk / "jobs.db").string(), "--data", (m_dir / "full-data").string(),
                                      "--port", "0"},
      server_exe()));
  ServerProcess& server = *m_servers.back();
  const int port = server.wait_listening();
  ASSERT_GT(port, 0) << server.stderr_text();
  const std::string head = post_head(port, "Content-Type: application/json\r\n");
  auto sweep = [](int k, int count) {
    return json{{"name", "full " + std::to_string(k)}, {"phi0", {0.85}}, {"H", {10 + k}},
                {"f_range", {{"min", 1e-5}, {"max", 1e-2}, {"count", count}}}, {"defaults", {{"L", 20}}}}.dump();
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
    if (status_of(answer) == 507) refused = k;
    else ASSERT_EQ(status_of(answer), 201) << answer;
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
