// Runs the jamflow kernel on a state read from a LAMMPS data file, for bench/vs-lammps: the
// step-0 forces (to compare with LAMMPS's) and the timed velocity-Verlet loop.
//
// Usage:
//   kernel_driver forces DATA F OUT          step-0 forces, "id fx fy" per mobile disk
//   kernel_driver run DATA F STEPS THREADS   times STEPS steps; prints one JSON line
//   kernel_driver scaling DATA F STEPS ROUNDS  1 against 2 threads, alternating round by round
//                                            from the same state; prints one JSON line
//   kernel_driver prepare L H F TIME OUT     a flowing phi0 = 0.85 state (bench_state.hpp)
//                                            written as a LAMMPS data file
// F is the body force per mass along x; dt = 0.05, skin = 0.3, k = eta = 1 as in the paper.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_state.hpp"
#include "jamflow/export.hpp"
#include "jamflow/integrator.hpp"
#include "jamflow/kernel_path.hpp"
#include "jamflow/neighbor_list.hpp"
#include "jamflow/observables.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/units.hpp"

namespace {

using namespace jamflow;
using namespace jamflow::bench;

// Carries the LAMMPS ids through the list's reordering of the disks.
void follow_order(const VerletList& list, std::vector<long>& ids) {
  const auto& order = list.order();
  if (order.empty()) return;
  std::vector<long> moved(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) moved[i] = ids[order[i]];
  ids.swap(moved);
}

int forces(const std::string& data, double body_force, const std::string& out_path) {
  Loaded loaded = read_lammps_data(data);
  VerletList list(k_skin);
  list.rebuild(loaded.state);
  list.rebuild(loaded.state);  // sorted by cell, as in a run
  follow_order(list, loaded.ids);
  compute_forces(loaded.state, list, LinearSpringDashpot{1.0, 1.0}, body_force);
  std::ofstream out(out_path);
  out.precision(17);
  for (std::size_t i = 0; i < loaded.state.size(); ++i) {
    out << loaded.ids[i] << ' ' << loaded.state.fx[i] << ' ' << loaded.state.fz[i] << '\n';
  }
  return 0;
}

int run(const std::string& data, double body_force, long steps, int threads) {
  Loaded loaded = read_lammps_data(data);
  State& state = loaded.state;
  const LinearSpringDashpot law{1.0, 1.0};
  VerletList list(k_skin);
  list.set_threads(threads);
  list.rebuild(state);
  list.rebuild(state);  // the first build keeps the file's order; the second sorts by cell
  follow_order(list, loaded.ids);
  compute_forces(state, list, law, body_force);
  const std::int64_t builds_before = list.builds();
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpu_start = std::clock();
  for (long step = 0; step < steps; ++step) velocity_verlet_step(state, list, law, body_force, k_dt);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // The process's CPU time (all threads): on a loaded machine, the time it actually ran.
  const double cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("{\"mobile\": %zu, \"steps\": %ld, \"threads\": %d, \"seconds\": %.6g, \"particle_steps_per_s\": %.6g, "
              "\"Q\": %.10g, \"builds\": %lld, \"peak_rss_mib\": %.1f, \"kernel_path\": \"%s\", \"pairs\": %zu, "
              "\"slots\": %zu, \"near_plates\": %zu, \"cpu_seconds\": %.6g}\n",
              state.size(), steps, threads, seconds, static_cast<double>(state.size()) * steps / seconds,
              mass_flux(state), static_cast<long long>(list.builds() - builds_before), usage.ru_maxrss / 1024.0,
              kernel_path_name(kernel_path()), list.pairs(), list.slots(), list.near_plates().size(), cpu_seconds);
  return 0;
}

// Each round runs STEPS steps on 1 thread, then the same STEPS from the same state on 2, so both
// see the machine as it is in that round (its slow swings last seconds); the median of the
// rounds' speedups is then a steadier figure than a ratio of two separately taken bests. Also
// checks that both end bit-identical.
int scaling(const std::string& data, double body_force, long steps, int rounds) {
  Loaded loaded = read_lammps_data(data);
  const LinearSpringDashpot law{1.0, 1.0};
  {
    VerletList sorter(k_skin);
    sorter.rebuild(loaded.state);
    sorter.rebuild(loaded.state);  // start from the cell-sorted order, as a run does
  }
  const State start = loaded.state;
  const auto timed = [&](int threads, State& state) {
    VerletList list(k_skin);
    list.set_threads(threads);
    list.rebuild(state);
    compute_forces(state, list, law, body_force);
    const auto begin = std::chrono::steady_clock::now();
    for (long step = 0; step < steps; ++step) velocity_verlet_step(state, list, law, body_force, k_dt);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  };
  std::vector<double> speedups;
  double best_one = 1e300, best_two = 1e300;
  bool identical = true;
  for (int round = 0; round < rounds; ++round) {
    State one = start, two = start;
    const double t1 = timed(1, one);
    const double t2 = timed(2, two);
    best_one = std::min(best_one, t1);
    best_two = std::min(best_two, t2);
    speedups.push_back(t1 / t2);
    identical = identical && one.x == two.x && one.z == two.z && one.vx == two.vx && one.vz == two.vz;
  }
  std::sort(speedups.begin(), speedups.end());
  const double median = speedups.size() % 2 ? speedups[speedups.size() / 2]
                                            : 0.5 * (speedups[speedups.size() / 2 - 1] + speedups[speedups.size() / 2]);
  const double n = static_cast<double>(start.size()) * static_cast<double>(steps);
  std::printf("{\"mobile\": %zu, \"steps\": %ld, \"rounds\": %d, \"best_rate_1\": %.6g, \"best_rate_2\": %.6g, "
              "\"speedup_of_bests\": %.4g, \"median_round_speedup\": %.4g, \"min_round_speedup\": %.4g, "
              "\"max_round_speedup\": %.4g, \"bit_identical\": %s}\n",
              start.size(), steps, rounds, n / best_one, n / best_two, best_one / best_two, median, speedups.front(),
              speedups.back(), identical ? "true" : "false");
  return identical ? 0 : 1;
}

int prepare(int L, double H, double body_force, double time, const std::string& out_path) {
  const State state = prepare_flowing_state(L, H, body_force, time);
  std::ofstream out(out_path);
  write_lammps_data(state, out);
  return out ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string verb = argc > 1 ? argv[1] : "";
    if (verb == "forces" && argc == 5) return forces(argv[2], std::atof(argv[3]), argv[4]);
    if (verb == "run" && argc == 6) return run(argv[2], std::atof(argv[3]), std::atol(argv[4]), std::atoi(argv[5]));
    if (verb == "scaling" && argc == 6) {
      return scaling(argv[2], std::atof(argv[3]), std::atol(argv[4]), std::atoi(argv[5]));
    }
    if (verb == "prepare" && argc == 7) {
      return prepare(std::atoi(argv[2]), std::atof(argv[3]), std::atof(argv[4]), std::atof(argv[5]), argv[6]);
    }
    std::fprintf(stderr, "usage: kernel_driver forces DATA F OUT | kernel_driver run DATA F STEPS THREADS | "
                         "kernel_driver scaling DATA F STEPS ROUNDS | kernel_driver prepare L H F TIME OUT\n");
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return 1;
  }
}
