// Live progress of a sweep, as a bar on a terminal and as log lines elsewhere.
#include "watch.hpp"

#include <chrono>
#include <cstdlib>
#include <ostream>
#include <sstream>
#include <thread>

#include "progress.hpp"

namespace jamflow::client {

namespace {

// An fc_search can have nothing queued or running between two of its steps; it has ended
// when its search says so.
bool search_still_running(const ApiClient& api, const std::string& id) {
  const auto fc = api.get("/v1/sweeps/" + url_encode(id) + "/fc");
  return fc.is_object() && fc.contains("search") && fc["search"].is_object() &&
         fc["search"].value("state", std::string()) == "running";
}

}  // namespace

int watch_sweep(const ApiClient& api, const std::string& id, const WatchOptions& options, std::ostream& out) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const std::string path = "/v1/sweeps/" + url_encode(id);
  std::optional<double> last_steps;
  Clock::time_point last_steps_time;
  std::optional<double> rate;
  std::int64_t last_finished = -1;
  Clock::time_point last_line = start;
  int unreachable = 0;
  SweepProgress progress;
  while (true) {
    bool ended = false;
    try {
      progress = parse_sweep_progress(api.get(path));
      ended = progress.ended && !(progress.kind == "fc_search" && search_still_running(api, id));
      // The sweep's own live rate (its running jobs' heartbeats, summed by the server); when it
      // has none yet (short jobs finish between heartbeats), the change in particle-steps done
      // between polls, smoothed. Other sweeps' jobs never count.
      const std::optional<double> live = ended ? std::nullopt : progress.particle_steps_per_s;
      const auto now = Clock::now();
      if (live && *live > 0) {
        rate = live;
      } else if (progress.particle_steps_done) {
        if (last_steps) {
          const double dt = std::chrono::duration<double>(now - last_steps_time).count();
          if (dt > 0 && *progress.particle_steps_done > *last_steps) {
            const double sample = (*progress.particle_steps_done - *last_steps) / dt;
            rate = rate ? 0.7 * *rate + 0.3 * sample : sample;
          }
        }
        last_steps = progress.particle_steps_done;
        last_steps_time = now;
      }
      unreachable = 0;
    } catch (const CliError& error) {
      if (error.code() != k_exit_unreachable || ++unreachable >= options.max_unreachable) {
        if (options.terminal) out << "\n";
        throw;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(options.interval_s));
      continue;
    }
    if (progress.id.empty()) progress.id = id;
    const auto now = Clock::now();
    if (options.terminal) {
      out << "\r" << format_progress_bar(progress, rate) << "\x1b[K" << std::flush;
    } else if (progress.finished != last_finished || ended ||
               std::chrono::duration<double>(now - last_line).count() >= options.log_every_s) {
      out << format_progress_line(progress, rate) << "\n" << std::flush;
      last_line = now;
    }
    last_finished = progress.finished;
    if (ended) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(options.interval_s));
  }
  if (options.terminal) out << "\n";
  auto count = [&](const char* state) {
    const auto it = progress.counts.find(state);
    return it == progress.counts.end() ? std::int64_t{0} : it->second;
  };
  const auto failed = count("failed");
  const auto cancelled = count("cancelled");
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  out << "sweep " << progress.id << " ended: " << count("done") << " done, " << failed << " failed, " << cancelled
      << " cancelled (watched for " << format_duration(elapsed) << ")\n"
      << std::flush;
  return failed + cancelled > 0 ? k_exit_failed : k_exit_ok;
}

}  // namespace jamflow::client
