// Google Benchmark cases for the kernel's hot parts: the force loop, the neighbour-list build,
// the integration half-steps and one full velocity-Verlet step, on a flowing phi0 = 0.85
// state, for 1 and 2 threads. Run from the build folder: build/bench/bench_kernel.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <utility>

#include "../bench_state.hpp"
#include "jamflow/export.hpp"
#include "jamflow/integrator.hpp"

namespace {

using namespace jamflow;

// The flowing state of an (L, H) channel that bench/vs-lammps prepared (state-LxH.data in
// $JAMFLOW_BENCH_STATES, default ./vs-lammps, i.e. run from the build folder), else prepared
// here the same way and saved there.
const State& flowing_state(int L, int H) {
  static std::map<std::pair<int, int>, State> cache;
  auto found = cache.find({L, H});
  if (found != cache.end()) return found->second;
  const char* folder = std::getenv("JAMFLOW_BENCH_STATES");
  const std::string path =
      std::string(folder ? folder : "vs-lammps") + "/state-" + std::to_string(L) + "x" + std::to_string(H) + ".data";
  State state;
  if (std::ifstream(path).good()) {
    state = jamflow::bench::read_lammps_data(path).state;
  } else {
    state = jamflow::bench::prepare_flowing_state(L, H, 0.05 / H, 200.0);
    std::ofstream out(path);
    write_lammps_data(state, out);
  }
  return cache.emplace(std::make_pair(L, H), std::move(state)).first->second;
}

// The body force the state was prepared with, as in bench/vs-lammps.
double body_force_of(const benchmark::State& bench) { return 0.05 / static_cast<double>(bench.range(1)); }

void set_counters(benchmark::State& bench, const State& state) {
  bench.counters["particle_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.size()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Forces(benchmark::State& bench) {
  State state = flowing_state(static_cast<int>(bench.range(0)), static_cast<int>(bench.range(1)));
  VerletList list(0.3);
  list.set_threads(static_cast<int>(bench.range(2)));
  list.rebuild(state);
  list.rebuild(state);  // the first build keeps the file's order; the second sorts by cell
  const LinearSpringDashpot law{1.0, 1.0};
  for (auto _ : bench) {
    const PlateTally tally = compute_forces(state, list, law, body_force_of(bench));
    benchmark::DoNotOptimize(tally);
  }
  set_counters(bench, state);
}

void BM_Rebuild(benchmark::State& bench) {
  State state = flowing_state(static_cast<int>(bench.range(0)), static_cast<int>(bench.range(1)));
  VerletList list(0.3);
  list.set_threads(static_cast<int>(bench.range(2)));
  for (auto _ : bench) {
    list.rebuild(state);
    benchmark::DoNotOptimize(list.pair_second().data());
  }
  set_counters(bench, state);
}

void BM_Integrate(benchmark::State& bench) {
  State state = flowing_state(static_cast<int>(bench.range(0)), static_cast<int>(bench.range(1)));
  for (auto _ : bench) {
    integrate_step_one(state, 0.0);  // dt = 0 keeps the state fixed; the work is the same
    integrate_step_two(state, 0.0);
    benchmark::DoNotOptimize(state.x.data());
  }
  set_counters(bench, state);
}

void BM_Step(benchmark::State& bench) {
  State state = flowing_state(static_cast<int>(bench.range(0)), static_cast<int>(bench.range(1)));
  VerletList list(0.3);
  list.set_threads(static_cast<int>(bench.range(2)));
  list.rebuild(state);
  list.rebuild(state);  // the first build keeps the file's order; the second sorts by cell
  const LinearSpringDashpot law{1.0, 1.0};
  compute_forces(state, list, law, body_force_of(bench));
  for (auto _ : bench) {
    const PlateTally tally = velocity_verlet_step(state, list, law, body_force_of(bench), 0.05);
    benchmark::DoNotOptimize(tally);
  }
  bench.counters["builds"] = static_cast<double>(list.builds());
  set_counters(bench, state);
}

void sizes(benchmark::internal::Benchmark* bench) {
  for (const auto& [L, H] : {std::pair{100, 100}, std::pair{200, 400}}) {
    for (int threads : {1, 2}) bench->Args({L, H, threads});
  }
  bench->ArgNames({"L", "H", "threads"})->Unit(benchmark::kMicrosecond)->UseRealTime();
  // The machine is shared: the fastest repetition is the least disturbed one.
  bench->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
}

BENCHMARK(BM_Forces)->Apply(sizes);
BENCHMARK(BM_Rebuild)->Apply(sizes);
BENCHMARK(BM_Integrate)
    ->Args({100, 100, 1})
    ->Args({200, 400, 1})
    ->ArgNames({"L", "H", "threads"})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); });
BENCHMARK(BM_Step)->Apply(sizes);

}  // namespace

BENCHMARK_MAIN();
