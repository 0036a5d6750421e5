// The f50 estimator (analysis/f50_estimate.hpp) on runs read from standard input, one per line:
// "f seed flows" (flows 1 or 0). Prints the estimate as one JSON object. For records whose runs
// come from several sweeps (bench/f50-real's reference design): the same estimator as /fc.
//
//   build/bench/f50_estimate < runs.txt
#include <cmath>
#include <cstdio>
#include <iostream>
#include <vector>

#include "jamflow/analysis/f50_estimate.hpp"

int main() {
  std::vector<jamflow::analysis::SampleRun> runs;
  double f = 0.0;
  unsigned long long seed = 0;
  int flows = 0;
  while (std::cin >> f >> seed >> flows) runs.push_back({f, seed, flows != 0});
  if (runs.empty()) {
    std::fprintf(stderr, "f50_estimate: no runs on standard input (lines of: f seed flows)\n");
    return 2;
  }
  const auto e = jamflow::analysis::estimate_f50(runs, jamflow::analysis::prior_of_runs(runs));
  std::printf(
      "{\"ok\": %s, \"f_c\": %.6g, \"ci_low\": %.6g, \"ci_high\": %.6g, \"w\": %.4g, \"half_width\": %.4g, "
      "\"bounded\": %s, \"runs\": %d, \"seeds\": %d, \"flowing\": %d, \"reason\": \"%s\"}\n",
      e.ok ? "true" : "false", e.f_c, e.ci_low, e.ci_high, e.w, e.half_width, e.bounded ? "true" : "false", e.runs,
      e.seeds, e.flowing, e.reason.c_str());
  return 0;
}
