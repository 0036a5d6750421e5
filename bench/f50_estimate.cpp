// The f50 estimator (analysis/f50_estimate.hpp) on runs read from standard input, one per line:
// "f seed flows [Q/Q_th]" (flows 1 or 0; the fourth field, a steady Q in units of Q_th, only for
// runs that reached the steady rule). Prints the estimate as one JSON object. For records whose
// runs come from several sweeps (bench/f50-real's reference design): the same estimator as /fc.
//
//   build/bench/f50_estimate [--w-low W] < runs.txt      (W: the prior's lower end on w)
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "jamflow/analysis/f50_estimate.hpp"

int main(int argc, char** argv) {
  double w_low = jamflow::analysis::F50Prior{}.w_low;
  if (argc == 3 && std::string(argv[1]) == "--w-low") {
    w_low = std::stod(argv[2]);
  } else if (argc != 1) {
    std::fprintf(stderr, "usage: f50_estimate [--w-low W] < runs (lines of: f seed flows [Q/Q_th])\n");
    return 2;
  }
  std::vector<jamflow::analysis::SampleRun> runs;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    double f = 0.0, Q = 0.0;
    unsigned long long seed = 0;
    int flows = 0;
    if (!(in >> f >> seed >> flows)) continue;
    jamflow::analysis::SampleRun run{f, seed, flows != 0};
    if (in >> Q) run.Q = Q;
    runs.push_back(run);
  }
  if (runs.empty()) {
    std::fprintf(stderr, "f50_estimate: no runs on standard input (lines of: f seed flows [Q/Q_th])\n");
    return 2;
  }
  try {
    auto prior = jamflow::analysis::prior_of_runs(runs);
    prior.w_low = w_low;
    const auto e = jamflow::analysis::estimate_f50(runs, prior);
    std::printf(
        "{\"ok\": %s, \"f_c\": %.6g, \"ci_low\": %.6g, \"ci_high\": %.6g, \"w\": %.4g, \"half_width\": %.4g, "
        "\"bounded\": %s, \"runs\": %d, \"seeds\": %d, \"flowing\": %d, \"steady_Q_runs\": %d, \"Q_slope\": %.4g, "
        "\"reason\": \"%s\"}\n",
        e.ok ? "true" : "false", e.f_c, e.ci_low, e.ci_high, e.w, e.half_width, e.bounded ? "true" : "false", e.runs,
        e.seeds, e.flowing, e.steady_Q_runs, e.Q_slope, e.reason.c_str());
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "f50_estimate: %s\n", error.what());
    return 2;
  }
  return 0;
}
