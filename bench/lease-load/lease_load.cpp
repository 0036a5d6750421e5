// Load on the lease API: N simulated workers (threads, no simulation) on loopback claim tiny
// jobs from a real jamflow-server (in this process, its own HTTP threads), heartbeat every few
// seconds while a job "runs" (a sleep), and complete it, while R readers poll the sweep's
// progress (GET /v1/sweeps/{id}, as `jamflow watch` and the dashboard do). Prints claims per
// second, p50/p99 of claim, heartbeat, complete and read latencies, and checks in the store that
// every job reached done exactly once and none was lost.
//
// --ab runs rounds alternately with reads through the writer's one connection
// (read_connections 0, the server before issue 14) and with read connections of their own
// (ServerOptions::read_connections), A B A B ..., each round on a fresh database, so both are
// measured in the same run under the same machine load. --ab-connections alternates the
// workers' HTTP connections instead: one per request, then kept alive and reused
// (HttpQueueOptions). A benchmark: it prints figures and exits 1 only when a job was lost or
// run twice.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <httplib.h>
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
    auto q = [&](double p) {
      return seconds.empty() ? 0.0 : seconds[static_cast<std::size_t>(p * (seconds.size() - 1))];
    };
    std::printf("  %-10s p50 %8.2f ms   p99 %8.2f ms   max %8.2f ms   (%zu calls)\n", name, 1e3 * q(0.5), 1e3 * q(0.99),
                1e3 * q(1.0), seconds.size());
  }
};

std::string tiny_scene(int seed) {
  return nlohmann::json{{"phi0", 0.8},
                        {"H", 6},
                        {"L", 6},
                        {"f", 0.01},
                        {"seed", seed},
                        {"prep_time", 5},
                        {"stop", {{"rule", "fixed"}, {"time", 20}}},
                        {"max_time", 1e6}}
      .dump();
}

struct Load {
  int workers = 500, jobs = 5000, server_threads = 16, readers = 20;
  double job_min_s = 0.5, job_max_s = 3.0, heartbeat_s = 2.0, read_every_s = 0.1;
  std::size_t max_connections = 256;
};

// What one round varies: the server's read connections and the workers' connection reuse.
struct Mode {
  int read_connections = 16;
  bool keep_alive = false;
  std::string describe() const {
    return "read_connections " + std::to_string(read_connections) +
           (read_connections == 0 ? " (reads share the writer's connection)"
                                  : " (readers have their own connections)") +
           ", workers' connections " + (keep_alive ? "kept alive" : "one per request");
  }
};

struct RoundFigures {
  double wall = 0.0, claims_per_s = 0.0, claim_p50 = 0.0, claim_p99 = 0.0, read_p50 = 0.0, read_p99 = 0.0;
  int wrong = 0, unavailable = 0, read_errors = 0;
};

double quantile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

RoundFigures run_round(const Load& load, const Mode& mode) {
  char dir_template[] = "/tmp/jamflow-lease-load-XXXXXX";
  if (::mkdtemp(dir_template) == nullptr) throw std::runtime_error("mkdtemp failed");
  const std::string dir = dir_template;
  jamflow::http::ServerOptions options;
  options.db_path = dir + "/jobs.db";
  options.data_dir = dir + "/data";
  options.search_poll = std::chrono::milliseconds(0);
  options.threads = load.server_threads;
  options.read_connections = mode.read_connections;
  options.max_connections = load.max_connections;
  std::int64_t sweep_id = 0;
  {
    jamflow::store::JobStore store = jamflow::store::JobStore::open(options.db_path);
    jamflow::store::SweepSubmission submission{"load", "{}", 0, 3, {}};
    for (int i = 0; i < load.jobs; ++i) submission.scenes.push_back(tiny_scene(i + 1));
    sweep_id = store.submit_sweep(submission).sweep_id;
  }
  jamflow::http::ApiServer server(options);
  const int port = server.bind_to_any_port();
  std::thread serving([&] { server.listen_after_bind(); });
  const std::string url = "http://127.0.0.1:" + std::to_string(port);

  Samples claim_latency, heartbeat_latency, complete_latency, read_latency;
  std::atomic<int> claimed{0}, completed{0}, lost{0}, unavailable{0}, read_errors{0};
  std::atomic<bool> draining{true};
  const auto start = Clock::now();
  std::vector<std::thread> readers;
  readers.reserve(static_cast<std::size_t>(load.readers));
  for (int r = 0; r < load.readers; ++r) {
    readers.emplace_back([&] {
      while (draining) {
        httplib::Client client(url);
        client.set_connection_timeout(std::chrono::seconds(10));
        client.set_read_timeout(std::chrono::seconds(30));
        const auto t = Clock::now();
        const auto answer = client.Get("/v1/sweeps/" + std::to_string(sweep_id));
        if (answer && answer->status == 200)
          read_latency.add(since(t));
        else
          ++read_errors;
        std::this_thread::sleep_for(std::chrono::duration<double>(load.read_every_s));
      }
    });
  }
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(load.workers));
  for (int w = 0; w < load.workers; ++w) {
    threads.emplace_back([&, w] {
      std::mt19937_64 random(static_cast<unsigned>(w) * 7919U + 1U);
      std::uniform_real_distribution<double> duration(load.job_min_s, load.job_max_s);
      jamflow::worker::HttpQueueOptions connections;
      connections.keep_alive = mode.keep_alive;
      auto queue = jamflow::worker::open_http_queue(url, "", connections);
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
          try {
            const auto backlog = queue->backlog();
            if (backlog.queued == 0 && backlog.running == 0) return;
          } catch (const QueueUnavailable&) {
            ++unavailable;
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(200));
          continue;
        }
        ++claimed;
        double left = duration(random);
        while (left > 0.0) {
          const double step = std::min(left, load.heartbeat_s);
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
            if (verdict == jamflow::worker::WriteVerdict::applied)
              ++completed;
            else
              ++lost;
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
  draining = false;
  for (auto& t : readers) t.join();
  server.stop();
  serving.join();

  jamflow::store::JobStore store = jamflow::store::JobStore::open(options.db_path);
  // Exactly once: done, with one `done` event and one `running` event (leased once: a lease that
  // expired and was claimed again would be a job run twice, even if only one completion counted).
  int done_once = 0, wrong = 0, leased_again = 0;
  for (const auto& job : store.sweep_jobs(sweep_id)) {
    int done_events = 0, running_events = 0;
    const auto detail = store.get_job(job.id);  // kept: a range-for over a temporary's member dangles
    for (const auto& event : detail->events) {
      done_events += event.to_state == "done" ? 1 : 0;
      running_events += event.to_state == "running" ? 1 : 0;
    }
    if (running_events > 1) ++leased_again;
    if (job.state == jamflow::store::JobState::done && done_events == 1 && running_events == 1)
      ++done_once;
    else
      ++wrong;
  }
  std::printf("round, %s:\n", mode.describe().c_str());
  std::printf("  wall %.2f s: %.1f claims/s (%d claims, %d completions applied, %d refused, %d unavailable answers "
              "(503 or none), %d failed reads)\n",
              wall, claimed.load() / wall, claimed.load(), completed.load(), lost.load(), unavailable.load(),
              read_errors.load());
  RoundFigures figures;
  figures.wall = wall;
  figures.claims_per_s = claimed.load() / wall;
  figures.claim_p50 = quantile(claim_latency.seconds, 0.5);
  figures.claim_p99 = quantile(claim_latency.seconds, 0.99);
  figures.read_p50 = quantile(read_latency.seconds, 0.5);
  figures.read_p99 = quantile(read_latency.seconds, 0.99);
  figures.unavailable = unavailable.load();
  figures.read_errors = read_errors.load();
  claim_latency.print("claim");
  heartbeat_latency.print("heartbeat");
  complete_latency.print("complete");
  read_latency.print("read");
  const std::string integrity = store.integrity_check();
  std::printf("  exactly once: %d of %d jobs leased once and done with one done event, %d otherwise (%d leased "
              "more than once); integrity_check %s\n",
              done_once, load.jobs, wrong, leased_again, integrity.c_str());
  std::fflush(stdout);
  figures.wrong = wrong + (integrity == "ok" ? 0 : 1);
  std::filesystem::remove_all(dir);
  return figures;
}

double load_average() {
  double one = 0.0;
  if (FILE* file = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(file, "%lf", &one) != 1) one = 0.0;
    std::fclose(file);
  }
  return one;
}

}  // namespace

namespace {

// The bench itself; main() turns an escaped error into a message and exit status 1.
int run(int argc, char** argv) {
  CLI::App app{"lease_load: simulated workers against the lease API over loopback"};
  Load load;
  int rounds = 2, read_connections = 16;
  bool ab = false, ab_connections = false;
  std::string connections = "per-request";
  app.add_option("--workers", load.workers, "simulated workers (threads)")
      ->check(CLI::Range(1, 5000))
      ->capture_default_str();
  app.add_option("--jobs", load.jobs, "jobs in the sweep")->check(CLI::Range(1, 1000000))->capture_default_str();
  app.add_option("--job-min", load.job_min_s, "shortest simulated job, s")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  app.add_option("--job-max", load.job_max_s, "longest simulated job, s")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  app.add_option("--heartbeat", load.heartbeat_s, "seconds between heartbeats of a running job")
      ->check(CLI::Range(0.001, 3600.0))
      ->capture_default_str();
  app.add_option("--server-threads", load.server_threads, "the server's request threads")
      ->check(CLI::Range(3, 1024))
      ->capture_default_str();
  app.add_option("--readers", load.readers, "threads polling GET /v1/sweeps/{id}")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  app.add_option("--read-every", load.read_every_s, "each reader's pause between polls, s")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--read-connections", read_connections, "the server's read connections (0: share the writer's)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--max-connections", load.max_connections, "the server's cap on open connections")
      ->check(CLI::Range(std::size_t{16}, std::size_t{65536}))
      ->capture_default_str();
  app.add_option("--connections", connections, "the workers' HTTP connections: keep-alive or per-request")
      ->check(CLI::IsMember({"keep-alive", "per-request"}))
      ->capture_default_str();
  app.add_flag("--ab", ab, "alternate rounds: read_connections 0, then --read-connections, ...");
  app.add_flag("--ab-connections", ab_connections, "alternate rounds: per-request connections, then keep-alive, ...")
      ->excludes("--ab")
      ->excludes("--connections");
  app.add_option("--rounds", rounds, "with --ab or --ab-connections: rounds of each")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (load.job_min_s > load.job_max_s) {
    std::fprintf(stderr, "--job-min (%g) must not exceed --job-max (%g)\n", load.job_min_s, load.job_max_s);
    return 2;
  }

  std::printf("lease_load: %d workers, %d jobs of %.2f-%.2f s, heartbeat every %.2f s, %d readers every %.2f s, "
              "%d server threads, at most %zu connections; load average %.2f at start\n",
              load.workers, load.jobs, load.job_min_s, load.job_max_s, load.heartbeat_s, load.readers,
              load.read_every_s, load.server_threads, load.max_connections, load_average());
  const bool keep_alive = connections == "keep-alive";
  std::vector<Mode> modes{{read_connections, keep_alive}};
  if (ab) modes = {{0, keep_alive}, {read_connections, keep_alive}};
  if (ab_connections) modes = {{read_connections, false}, {read_connections, true}};
  const bool alternating = ab || ab_connections;
  std::vector<std::vector<RoundFigures>> figures(modes.size());
  int wrong = 0;
  for (int round = 0; round < (alternating ? rounds : 1); ++round) {
    for (std::size_t m = 0; m < modes.size(); ++m) {
      figures[m].push_back(run_round(load, modes[m]));
      wrong += figures[m].back().wrong;
      std::printf("  load average %.2f after the round\n", load_average());
    }
  }
  if (alternating) {
    std::printf("A/B summary (every round, in the order run: interleaved):\n");
    for (std::size_t m = 0; m < modes.size(); ++m) {
      std::printf("  %s:\n   ", modes[m].describe().c_str());
      for (const RoundFigures& f : figures[m]) {
        std::printf(
            "  [%.1f claims/s, claim p50 %.0f p99 %.0f ms, read p50 %.0f p99 %.0f ms, %d unavailable, %d failed reads]",
            f.claims_per_s, 1e3 * f.claim_p50, 1e3 * f.claim_p99, 1e3 * f.read_p50, 1e3 * f.read_p99, f.unavailable,
            f.read_errors);
      }
      std::printf("\n");
    }
  }
  return wrong == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "lease_load: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "lease_load: an unknown error\n");
  }
  return 1;
}
