// Prints the job queue's own cost per job next to a job's run time, and the particle-steps that
// shared preparation saves on a 10-force sweep (bench, not a test: it prints figures only).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/store/job_store.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using jamflow::store::JobStore;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

struct Latencies {
  std::vector<double> seconds;
  void add(double s) { seconds.push_back(s); }
  double mean() const {
    double sum = 0.0;
    for (double s : seconds) sum += s;
    return seconds.empty() ? 0.0 : sum / static_cast<double>(seconds.size());
  }
  double quantile(double q) const {
    if (seconds.empty()) return 0.0;
    std::vector<double> sorted = seconds;
    std::sort(sorted.begin(), sorted.end());
    return sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
  }
  void print(const char* name) const {
    std::printf("  %-10s mean %7.3f ms   p50 %7.3f ms   p99 %7.3f ms   (%zu calls)\n", name, 1e3 * mean(),
                1e3 * quantile(0.5), 1e3 * quantile(0.99), seconds.size());
  }
};

std::string scene_text(double phi0, double H, int L, double f, double stop_time, std::optional<double> prep_time) {
  nlohmann::json scene = {
      {"phi0", phi0}, {"H", H}, {"L", L}, {"f", f}, {"stop", {{"rule", "fixed"}, {"time", stop_time}}}};
  if (prep_time) scene["prep_time"] = *prep_time;
  return scene.dump();
}

// Runs jobs through the store exactly as a worker does (claim, run from the family's prepared
// state with heartbeats, complete) and times the store calls apart from the simulation.
void measure_queue(const std::string& db_path, int jobs, int heartbeats_per_job) {
  JobStore store = JobStore::open(db_path);
  std::vector<std::string> scenes;
  scenes.reserve(static_cast<std::size_t>(jobs));
  for (int i = 0; i < jobs; ++i) scenes.push_back(scene_text(0.8, 6, 6, 0.0005 * (i + 1), 20, 5.0));
  auto start = Clock::now();
  store.submit_sweep({"bench", "{}", 0, 3, scenes});
  const double submit_s = seconds_since(start);
  const std::int64_t worker = store.register_worker("bench", ::getpid());

  Latencies claim, heartbeat, complete, run;
  std::vector<unsigned char> prepared;
  while (true) {
    start = Clock::now();
    std::optional<jamflow::store::Lease> lease = store.claim(worker, 60.0);
    if (!lease) break;
    claim.add(seconds_since(start));
    start = Clock::now();
    const jamflow::Scene scene = jamflow::parse_scene_text(lease->scene_json);
    if (prepared.empty()) {
      jamflow::Simulation simulation(scene);
      simulation.run_until_prepared();
      prepared = simulation.checkpoint();
    }
    jamflow::Simulation simulation = jamflow::Simulation::from_prepared(scene, prepared);
    simulation.run();
    const std::string result = simulation.result().dump();
    run.add(seconds_since(start));
    const std::string progress = nlohmann::json{{"phase", "produce"}, {"steps", 1000}, {"Q_estimate", 0.1}}.dump();
    for (int h = 0; h < heartbeats_per_job; ++h) {
      start = Clock::now();
      store.heartbeat(lease->job_id, lease->token, progress, 60.0);
      heartbeat.add(seconds_since(start));
    }
    start = Clock::now();
    store.complete(lease->job_id, lease->token, result);
    complete.add(seconds_since(start));
  }
  std::printf("queue operations (SQLite WAL, synchronous=NORMAL, %s), %d tiny jobs, one process:\n", db_path.c_str(),
              jobs);
  std::printf("  submit     %7.3f ms for the sweep of %d scenes (%.3f ms per scene)\n", 1e3 * submit_s, jobs,
              1e3 * submit_s / jobs);
  claim.print("claim");
  heartbeat.print("heartbeat");
  complete.print("complete");
  run.print("tiny run");
  const double per_job = claim.mean() + heartbeats_per_job * heartbeat.mean() + complete.mean();
  std::printf("  per job: claim + %d heartbeats + complete = %.3f ms; the tiny job itself runs %.3f ms\n",
              heartbeats_per_job, 1e3 * per_job, 1e3 * run.mean());
  // A real job heartbeats every lease/4 = 15 s: one heartbeat per 15 s of run time.
  for (double job_seconds : {60.0, 600.0, 3600.0}) {
    const double overhead = claim.mean() + complete.mean() + (job_seconds / 15.0) * heartbeat.mean();
    std::printf("  a %6.0f s job (heartbeat every 15 s): queue %.3f ms = %.2e of its run time\n", job_seconds,
                1e3 * overhead, overhead / job_seconds);
  }
}

// One family, ten forces: preparation once versus once per force.
void measure_shared_preparation(double phi0, double H, int L, double stop_time) {
  std::vector<double> forces;
  for (int i = 1; i <= 10; ++i) forces.push_back(0.001 * i);
  const jamflow::Scene first = jamflow::parse_scene_text(scene_text(phi0, H, L, forces[0], stop_time, std::nullopt));
  auto start = Clock::now();
  jamflow::Simulation preparer(first);
  if (!preparer.run_until_prepared()) {
    std::printf("shared preparation: the family ended before the switch to f (unstable?); nothing to compare\n");
    return;
  }
  const std::int64_t preparation = preparer.progress().particle_steps;
  const double preparation_s = seconds_since(start);
  const std::vector<unsigned char> prepared = preparer.checkpoint();

  std::int64_t from_scratch_total = 0, shared_total = preparation;
  double production_s = 0.0;
  nlohmann::json first_result;
  for (double f : forces) {
    const jamflow::Scene scene = jamflow::parse_scene_text(scene_text(phi0, H, L, f, stop_time, std::nullopt));
    start = Clock::now();
    jamflow::Simulation simulation = jamflow::Simulation::from_prepared(scene, prepared);
    simulation.run();
    production_s += seconds_since(start);
    const nlohmann::json result = simulation.result();
    if (first_result.is_null()) first_result = result;
    // A result's particle_steps counts its preparation (the checkpoint carries the counter).
    const std::int64_t steps = result["particle_steps"].get<std::int64_t>();
    from_scratch_total += steps;
    shared_total += steps - preparation;
  }
  // Check on one force that the shared path is the from-scratch run, bit for bit.
  jamflow::Simulation scratch(first);
  scratch.run();
  const nlohmann::json scratch_result = scratch.result();
  const bool identical = scratch_result["Q"] == first_result["Q"] &&
                         scratch_result["particle_steps"] == first_result["particle_steps"] &&
                         scratch_result["plate_pressure"] == first_result["plate_pressure"];

  std::printf("\nshared preparation, 10-force sweep (phi0=%g H=%g L=%d, N=%lld, prep_time=%g, production %g, "
              "f = 0.001..0.010):\n",
              phi0, H, L, static_cast<long long>(jamflow::particle_count(first)), first.prep_time, stop_time);
  std::printf("  preparation (placement + FIRE + flow at prep_force): %lld particle-steps, %.2f s\n",
              static_cast<long long>(preparation), preparation_s);
  std::printf("  10 jobs from scratch: %lld particle-steps\n", static_cast<long long>(from_scratch_total));
  std::printf("  1 preparation + 10 from prepared: %lld particle-steps (10 productions took %.2f s)\n",
              static_cast<long long>(shared_total), production_s);
  std::printf("  saved: (10 - 1) x %lld = %lld particle-steps, %.1f %% of the from-scratch sweep\n",
              static_cast<long long>(preparation), 9 * static_cast<long long>(preparation),
              100.0 * static_cast<double>(9 * preparation) / static_cast<double>(from_scratch_total));
  std::printf("  from-prepared result identical to from-scratch (f = %g: Q, pressure, particle-steps): %s\n", forces[0],
              identical ? "yes" : "NO");
  std::printf("  Pi(phi0) = relaxed.plate_pressure = %.6g (FIRE-relaxed state at f = 0)\n",
              first_result["relaxed"]["plate_pressure"].get<double>());
}

}  // namespace

namespace {

// The bench itself; main() turns an escaped error into a message and exit status 1.
int run(int argc, char** argv) {
  CLI::App app{"queue_overhead: the job queue's cost per job, and what shared preparation saves"};
  std::string db_dir = std::filesystem::temp_directory_path().string();
  int jobs = 200, heartbeats = 4;
  double phi0 = 0.8, H = 20, stop_time = 100;
  int L = 50;
  app.add_option("--dir", db_dir, "folder for the scratch database (a local disk)");
  app.add_option("--jobs", jobs, "tiny jobs to push through the queue")->check(CLI::Range(1, 100000));
  app.add_option("--heartbeats", heartbeats, "heartbeats per tiny job")->check(CLI::Range(0, 1000));
  app.add_option("--phi0", phi0, "packing fraction of the 10-force sweep");
  app.add_option("--H", H, "channel width of the 10-force sweep");
  app.add_option("--L", L, "channel period of the 10-force sweep");
  app.add_option("--time", stop_time, "production time of each force");
  CLI11_PARSE(app, argc, argv);

  const std::string db_path = db_dir + "/jamflow-queue-bench-" + std::to_string(::getpid()) + ".db";
  measure_queue(db_path, jobs, heartbeats);
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(db_path + suffix);
  measure_shared_preparation(phi0, H, L, stop_time);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "queue_overhead: %s\n", error.what());
  } catch (...) {
    std::fprintf(stderr, "queue_overhead: an unknown error\n");
  }
  return 1;
}
