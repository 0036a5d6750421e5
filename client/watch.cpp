// Live progress of a sweep, as a bar on a terminal and as log lines elsewhere.
#include "watch.hpp"

#include <chrono>
#include <ostream>
#include <thread>

#include "progress.hpp"

namespace jamflow::client {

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
    try {
      progress = parse_sweep_progress(api.get(path));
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
    // Rate: the server's own figure when it has one, else the change in particle-steps done
    // between polls, smoothed so the bar does not flicker.
    if (progress.particle_steps_per_s) {
      rate = progress.particle_steps_per_s;
    } else if (progress.particle_steps_done) {
      if (last_steps) {
        const double dt = std::chrono::duration<double>(now - last_steps_time).count();
        if (dt > 0 && *progress.particle_steps_done >= *last_steps) {
          const double sample = (*progress.particle_steps_done - *last_steps) / dt;
          rate = rate ? 0.7 * *rate + 0.3 * sample : sample;
        }
      }
      last_steps = progress.particle_steps_done;
      last_steps_time = now;
    }
    if (options.terminal) {
      out << "\r" << format_progress_bar(progress, rate) << "\x1b[K" << std::flush;
    } else if (progress.finished != last_finished ||
               std::chrono::duration<double>(now - last_line).count() >= options.log_every_s || progress.ended) {
      out << format_progress_line(progress, rate) << "\n" << std::flush;
      last_line = now;
    }
    last_finished = progress.finished;
    if (progress.ended) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(options.interval_s));
  }
  if (options.terminal) out << "\n";
  auto count = [&](const char* state) {
    const auto it = progress.counts.find(state);
    return it == progress.counts.end() ? std::int64_t{0} : it->second;
  };
  const auto failed = count("failed");
  const auto canceled = count("canceled") + count("cancelled");
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  out << "sweep " << progress.id << " ended: " << count("done") << " done, " << failed << " failed, " << canceled
      << " canceled (watched for " << format_duration(elapsed) << ")\n"
      << std::flush;
  return failed + canceled > 0 ? k_exit_failed : k_exit_ok;
}

}  // namespace jamflow::client
