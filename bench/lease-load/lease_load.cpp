// Load on the lease API: N simulated workers (threads, no simulation) on loopback claim tiny
// jobs from a real jamflow-server (in this process, its own HTTP threads), heartbeat every few
// seconds while a job "runs" (a sleep), and complete it. Prints claims per second, p50/p99 of
// claim, heartbeat and complete latencies, and checks in the store that every job reached done
// exactly once and none was lost. A benchmark: it prints figures, it asserts nothing for CI.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "jamflow/http/server.hpp"
#include "jamflow/store/job_store.hpp"
#include "queue/http_queue.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using jamflow::worker::JobLease;
using jamflow::worker::QueueUnavailable;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Samples {
  std::mutex mutex;
  std::vector<double> seconds;
  void add(double s) {
    std::lock_guard lock(mutex);
    seconds.push_back(s);
  }
  void print(const char* name) {
    std::sort(seconds.begin(), seconds.end());
    auto q = [&](double p) { return seconds.empty() ? 0.0 : seconds[static_cast<std::size_t>(p * (seconds.size() - 1))]; };
    std::printf("  %-10s p50 %8.2f ms   p99 %8.2f ms   max %8.2f ms   (%zu calls)\n", name, 1e3 * q(0.5),
                1e3 * q(0.99), 1e3 * q(1.0), seconds.size());
  }
};

std::string tiny_scene(int seed) {
  return nlohmann::json{{"phi0", 0.8}, {"H", 6}, {"L", 6}, {"f", 0.01}, {"seed", seed}, {"prep_time", 5},
                        {"stop", {{"rule", "fixed"}, {"time", 20}}}, {"max_time", 1e6}}
      .dump();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lease_load: simulated workers against the lease API over loopback"};
  int workers = 500, jobs = 5000, server_threads = 16;
  double job_min_s = 0.5, job_max_s = 3.0, heartbeat_s = 2.0;
  app.add_option("--workers", workers, "simulated workers (threads)")->check(CLI::Range(1, 5000))->capture_default_str();
  app.add_option("--jobs", jobs, "jobs in the sweep")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--job-min", job_min_s, "shortest simulated job, s")->capture_default_str();
  app.add_option("--job-max", job_max_s, "longest simulated job, s")->capture_default_str();
  app.add_option("--heartbeat", heartbeat_s, "seconds between heartbeats of a running job")->capture_default_str();
  app.add_option("--server-threads", server_threads, "the server's request threads")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  char dir_template[] = "/tmp/jamflow-lease-load-XXXXXX";
  if (::mkdtemp(dir_template) == nullptr) return 1;
  const std::string dir = dir_template;
  jamflow::http::ServerOptions options;
  options.db_path = dir + "/jobs.db";
  options.data_dir = dir + "/data";
  options.search_poll = std::chrono::milliseconds(0);
  options.threads = server_threads;
  std::int64_t sweep_id = 0;
  {
    jamflow::store::JobStore store = jamflow::store::JobStore::open(options.db_path);
    jamflow::store::SweepSubmission submission{"load", "{}", 0, 3, {}};
    for (int i = 0; i < jobs; ++i) submission.scenes.push_back(tiny_scene(i + 1));
    sweep_id = store.submit_sweep(submission).sweep_id;
  }
  jamflow::http::ApiServer server(options);
  const int port = server.bind_to_any_port();
  std::thread serving([&] { server.listen_after_bind(); });
  const std::string url = "http://127.0.0.1:" + std::to_string(port);

  Samples claim_latency, heartbeat_latency, complete_latency;
  std::atomic<int> claimed{0}, completed{0}, lost{0}, unavailable{0};
  const auto start = Clock::now();
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w) {
    threads.emplace_back([&, w] {
      std::mt19937_64 random(static_cast<unsigned>(w) * 7919U + 1U);
      std::uniform_real_distribution<double> duration(job_min_s, job_max_s);
      auto queue = jamflow::worker::open_http_queue(url, "");
      std::int64_t id = 0;
      while (id == 0) {
        try {
          id = queue->register_worker("load", w);
        } catch (const QueueUnavailable&) {
          ++unavailable;
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
      }
      while (true) {
        std::optional<JobLease> lease;
        try {
          const auto t = Clock::now();
          lease = queue->claim(id, 30.0);
          claim_latency.add(since(t));
        } catch (const QueueUnavailable&) {
          ++unavailable;
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
          continue;
        }
        if (!lease) {
          const auto backlog = queue->backlog();
          if (backlog.queued == 0 && backlog.running == 0) return;
          std::this_thread::sleep_for(std::chrono::milliseconds(200));
          continue;
        }
        ++claimed;
        double left = duration(random);
        while (left > 0.0) {
          const double step = std::min(left, heartbeat_s);
          std::this_thread::sleep_for(std::chrono::duration<double>(step));
          left -= step;
          if (left > 0.0) {
            const auto t = Clock::now();
            try {
              queue->heartbeat(*lease, R"({"phase":"produce"})", 30.0);
              heartbeat_latency.add(since(t));
            } catch (const QueueUnavailable&) {
              ++unavailable;
            }
          }
        }
        while (true) {
          try {
            const auto t = Clock::now();
            const auto verdict = queue->complete(*lease, R"({"status":"flowing","Q":0.0,"particle_steps":0})");
            complete_latency.add(since(t));
            if (verdict == jamflow::worker::WriteVerdict::applied) ++completed;
            else ++lost;
            break;
          } catch (const QueueUnavailable&) {
            ++unavailable;
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
          }
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  const double wall = since(start);
  server.stop();
  serving.join();

  jamflow::store::JobStore store = jamflow::store::JobStore::open(options.db_path);
  int done_once = 0, wrong = 0;
  for (const auto& job : store.sweep_jobs(sweep_id)) {
    int done_events = 0;
    for (const auto& event : store.get_job(job.id)->events) done_events += event.to_state == "done" ? 1 : 0;
    if (job.state == jamflow::store::JobState::done && done_events == 1) ++done_once;
    else ++wrong;
  }
  std::printf("lease_load: %d workers, %d jobs of %.1f-%.1f s, heartbeat every %.1f s, %d server threads\n", workers,
              jobs, job_min_s, job_max_s, heartbeat_s, server_threads);
  std::printf("  wall %.2f s: %.1f claims/s (%d claims, %d completions applied, %d refused, %d unavailable answers)\n",
              wall, claimed.load() / wall, claimed.load(), completed.load(), lost.load(), unavailable.load());
  claim_latency.print("claim");
  heartbeat_latency.print("heartbeat");
  complete_latency.print("complete");
  std::printf("  exactly once: %d of %d jobs done with one done event, %d otherwise; integrity_check %s\n", done_once,
              jobs, wrong, store.integrity_check().c_str());
  std::filesystem::remove_all(dir);
  return wrong == 0 ? 0 : 1;
}
