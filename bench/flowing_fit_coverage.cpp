// How often flowing_fit's 95 % interval holds the true f_50, on runs drawn as a search draws them.
//
// A benchmark, not a test: it prints figures. Each trial draws every run's side from
// P(flow | f) = 1 / (1 + exp(-(ln f - ln f_50) / w)) (f_50 = 1), places the forces as a design
// does, fits analysis::fit_flowing_logistic (the server's /fc flowing_fit) and counts the trials
// whose interval holds f_50. Designs:
//   bisection K   fc_search's: first bracket [f_est/2, 2 f_est] with f_est = f_50 e^u, u uniform
//                 in [-0.3, 0.3] (the continuum estimate's scatter), log bisection to
//                 (f_high - f_low)/f_high <= 0.05, then K replicas of each end (fc_search.replicas);
//                 trials whose first pair does not bracket are left out, as the search widens them
//   grid          bench/flowing-fraction's: 8 forces (0.6 .. 1.4 x a reference f_c within 10 % of
//                 f_50, as (b)'s f_c is a sample of the band) x 3 runs
// The widths w span what bench/flowing-fraction measured at H = 50-100 (0.04-0.1 in ln f).
//   build/bench/flowing_fit_coverage [trials]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "jamflow/analysis/flowing_logistic.hpp"

namespace ja = jamflow::analysis;

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 400;
  std::printf("flowing_fit's 95 %% interval against the true f_50 = 1, %d trials per line\n", trials);
  std::printf("%-14s %6s %9s %10s %18s\n", "design", "w", "fits", "coverage", "mean ln(high/low)");
  for (const double w : {0.02, 0.05, 0.1}) {
    for (const int replicas : {-1, 0, 3, 8}) {  // -1: the grid
      std::mt19937_64 rng(42);
      std::uniform_real_distribution<double> uniform(0.0, 1.0), scatter(-0.3, 0.3);
      const auto flows = [&](double f) { return uniform(rng) < 1.0 / (1.0 + std::exp(-std::log(f) / w)); };
      int fits = 0, covered = 0;
      double widths = 0.0;
      for (int trial = 0; trial < trials; ++trial) {
        std::vector<ja::SideSample> runs;
        if (replicas < 0) {
          const double reference = std::exp(scatter(rng) / 3.0);  // the (b) f_c it is centred on
          for (const double m : {0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.4}) {
            for (int r = 0; r < 3; ++r) runs.push_back({m * reference, flows(m * reference)});
          }
        } else {
          const double estimate = std::exp(scatter(rng));
          double low = estimate / 2.0, high = estimate * 2.0;
          const bool low_flows = flows(low), high_flows = flows(high);
          if (low_flows || !high_flows) continue;
          runs = {{low, false}, {high, true}};
          while ((high - low) / high > 0.05) {
            const double mid = std::sqrt(low * high);
            const bool side = flows(mid);
            runs.push_back({mid, side});
            (side ? high : low) = mid;
          }
          for (int r = 0; r < replicas; ++r) {
            runs.push_back({low, flows(low)});
            runs.push_back({high, flows(high)});
          }
        }
        const auto fit = ja::fit_flowing_logistic(runs);
        if (!fit.ok) continue;
        ++fits;
        if (fit.f_low <= 1.0 && 1.0 <= fit.f_high) ++covered;
        widths += std::log(fit.f_high / fit.f_low);
      }
      char design[32];
      if (replicas < 0) {
        std::snprintf(design, sizeof design, "grid 8 x 3");
      } else {
        std::snprintf(design, sizeof design, "bisection %d", replicas);
      }
      std::printf("%-14s %6.2f %9d %10.3f %18.3f\n", design, w, fits, fits ? double(covered) / fits : 0.0,
                  fits ? widths / fits : 0.0);
    }
  }
  return 0;
}
