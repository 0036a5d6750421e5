// common/log: the line's format against gmtime_r, one write(2) per line, lines of concurrent
// processes never mixed, and no lock a forked child could inherit held.
#include "jamflow/common/log.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using jamflow::common::k_log_line_max;
using jamflow::common::log_info;
using jamflow::common::log_prefix;
using jamflow::common::LogLevel;
using Clock = std::chrono::system_clock;

// The prefix as gmtime_r spells it: the independent reference for the date arithmetic.
std::string reference_prefix(LogLevel level, Clock::time_point when) {
  const auto since_epoch = std::chrono::duration_cast<std::chrono::milliseconds>(when.time_since_epoch()).count();
  const std::time_t seconds = static_cast<std::time_t>(since_epoch / 1000);
  std::tm utc{};
  ::gmtime_r(&seconds, &utc);
  char text[64];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ %s ", utc.tm_year + 1900, utc.tm_mon + 1,
                utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, static_cast<int>(since_epoch % 1000),
                jamflow::common::log_level_name(level));
  return text;
}

Clock::time_point at_ms(long long ms) { return Clock::time_point{std::chrono::milliseconds{ms}}; }

// Runs `body` with stderr going into a pipe and returns what it wrote; `body` may fork.
template <class Body> std::string capture_stderr(Body body) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const int saved = ::dup(STDERR_FILENO);
  ::dup2(fds[1], STDERR_FILENO);
  ::close(fds[1]);
  std::string text;
  std::thread reader([&] {
    char buffer[65536];
    ssize_t got = 0;
    while ((got = ::read(fds[0], buffer, sizeof buffer)) > 0) text.append(buffer, static_cast<std::size_t>(got));
  });
  body();
  ::dup2(saved, STDERR_FILENO);  // the last write end closes: the reader sees the end
  ::close(saved);
  reader.join();
  ::close(fds[0]);
  return text;
}

// Runs `body` with stderr on /dev/null (for a body that logs without pause).
template <class Body> void with_stderr_discarded(Body body) {
  const int null = ::open("/dev/null", O_WRONLY);
  const int saved = ::dup(STDERR_FILENO);
  ::dup2(null, STDERR_FILENO);
  ::close(null);
  body();
  ::dup2(saved, STDERR_FILENO);
  ::close(saved);
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(Log, PrefixMatchesGmtimeOnLeapDaysAndRandomInstants) {
  EXPECT_EQ(log_prefix(LogLevel::info, at_ms(1797451460123)), "2026-12-16T20:04:20.123Z INFO ");
  EXPECT_EQ(log_prefix(LogLevel::warn, at_ms(0)), "1970-01-01T00:00:00.000Z WARN ");
  EXPECT_EQ(log_prefix(LogLevel::error, at_ms(951868799999)), "2000-02-29T23:59:59.999Z ERROR ");
  EXPECT_EQ(log_prefix(LogLevel::info, at_ms(4107542400000)), "2100-03-01T00:00:00.000Z INFO ");  // 2100: no Feb 29
  std::mt19937_64 random(34);
  // 1970 to 2200 (system_clock counts nanoseconds in 64 bits: it ends in 2262)
  std::uniform_int_distribution<long long> instant(0, 7'258'118'400'000LL);
  for (int i = 0; i < 20000; ++i) {
    const auto when = at_ms(instant(random));
    ASSERT_EQ(log_prefix(LogLevel::info, when), reference_prefix(LogLevel::info, when));
  }
}

TEST(Log, OneLineIsOneWriteCutAtTheLineMaximum) {
  const std::string long_message(3 * k_log_line_max, 'x');
  const std::string text = capture_stderr([&] {
    log_info("short job=%d", 17);
    log_info("%s", long_message.c_str());
  });
  const std::vector<std::string> lines = lines_of(text);
  ASSERT_EQ(lines.size(), 2u);
  const std::regex prefix(R"(^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z INFO )");
  EXPECT_TRUE(std::regex_search(lines[0], prefix)) << lines[0];
  EXPECT_TRUE(lines[0].ends_with(" INFO short job=17")) << lines[0];
  EXPECT_TRUE(std::regex_search(lines[1], prefix));
  EXPECT_EQ(lines[1].size() + 1, k_log_line_max - 1);  // cut, and the newline still written
  EXPECT_EQ(text.back(), '\n');
}

TEST(Log, LinesOfConcurrentProcessesNeverMix) {
  constexpr int k_processes = 4;
  constexpr int k_lines = 2000;
  const std::string text = capture_stderr([] {
    std::vector<pid_t> children;
    for (int p = 0; p < k_processes; ++p) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        const std::string body(1500, static_cast<char>('a' + p));  // most of a line, over 1 KiB
        for (int i = 0; i < k_lines; ++i) log_info("worker=%d line=%d %s end", p, i, body.c_str());
        ::_exit(0);
      }
      children.push_back(pid);
    }
    for (const pid_t pid : children) ::waitpid(pid, nullptr, 0);
  });
  const std::vector<std::string> lines = lines_of(text);
  ASSERT_EQ(lines.size(), static_cast<std::size_t>(k_processes * k_lines));
  const std::regex whole(R"(^\S+ INFO worker=(\d) line=\d+ ([a-d])\2{1499} end$)");
  std::smatch match;
  for (const std::string& line : lines) {
    ASSERT_TRUE(std::regex_match(line, match, whole)) << line.substr(0, 80);
    ASSERT_EQ(match[2].str()[0], static_cast<char>('a' + std::stoi(match[1].str())));
  }
}

// A thread logs without pause while the main thread forks children that log one line and exit.
// A logger holding a lock (spdlog's sink mutex; glibc's time-zone lock inside gmtime_r) hangs a
// child forked while another thread held it: 113 of 200 children with spdlog 1.10, 8 of 500
// with the gmtime_r version of this file (docs/records/log-2026-12-25/).
TEST(Log, AChildForkedWhileAnotherThreadLogsCanLog) {
  constexpr int k_forks = 300;
  int hung = 0;
  with_stderr_discarded([&] {
    std::atomic<bool> stop{false};
    std::thread chatter([&] {
      while (!stop) log_info("chatter");
    });
    for (int i = 0; i < k_forks; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        log_info("child %d", i);
        ::_exit(0);
      }
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      int status = 0;
      while (::waitpid(pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
          ++hung;
          ::kill(pid, SIGKILL);
          ::waitpid(pid, &status, 0);
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    stop = true;
    chatter.join();
  });
  EXPECT_EQ(hung, 0) << hung << " of " << k_forks << " children hung at their first log line";
}

}  // namespace
