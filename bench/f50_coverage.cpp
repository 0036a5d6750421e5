// Coverage of the f_c search's 95 % interval on synthetic sides: each search runs the design of
// server/search (next_round, 2 workers: rounds of 2 runs) against sides drawn from a logistic
// band P(flow | f) = 1/(1 + exp(-(ln f - ln f_50)/w)) with a known f_50, one fresh seed a run,
// and counts how often the interval it stops with holds the true f_50 (conv_covered: among the
// searches that met ci, the ones an early stop on runs that look sharp would hurt).
//
//   build/bench/f50_coverage [--searches 1000] [--ci 0.1] [--max-jobs 128] [--workers 2]
//                            [--w 0.02,0.05,0.1,0.15,0.2] [--seed 1] [--offset 0.5] [--grid]
//                            [--w-low W] [--Q-slope 0] [--Q-fraction 1]
//
// --Q-slope b > 0 gives the runs a steady Q from the censored model of analysis/f50_estimate.hpp,
// ln(Q/Q_th) = b (ln f - ln f_50) + b w eps with the side's own logistic eps (Q > Q_th exactly
// when the run flows); a run whose Q lies in the window [0.3, 3] Q_th reports it with probability
// --Q-fraction (the others were classified early: a side only). --w-low sets the prior's
// lower end on w (DesignOptions::w_low; default the estimator's).
//
// The continuum estimate the prior is centred on is off by a factor exp(U(-offset, offset)) from
// the true f_50 (the recorded series: within 1.6). --grid also runs, per search, the fixed design
// the paper's way (8 forces equally spaced in ln f over f_est/2 .. 2 f_est, seeds added in
// columns of 8 runs until the same estimator meets ci or max-jobs x 4 runs) and prints its runs,
// the search's runs beside it and their ratio. Prints one line per w (a table) and exits 0.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "jamflow/analysis/f50_estimate.hpp"
#include "jamflow/search/f50_design.hpp"

namespace {

using jamflow::analysis::SampleRun;

struct Outcome {
  bool covered = false;
  bool converged = false;
  int runs = 0;
  int steady_Q_runs = 0;
  double half_width = 0.0;
};

struct SteadyQModel {
  double slope = 0.0;  // b = d ln Q / d ln f; 0: runs give their side only
  double fraction = 1.0;
};

// One run: its side, u < sigmoid(z) with one uniform u (the stream of the record's tables when
// the model is off), and its steady Q from the same draw: u < sigmoid(z) exactly when
// z - logit(u) > 0, so eps = -logit(u).
SampleRun draw_run(std::mt19937_64& rng, double f, std::uint64_t seed, double ln_f50, double w, const SteadyQModel& q) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double z = (std::log(f) - ln_f50) / w;
  const double draw = u(rng);
  SampleRun run{f, seed, draw < 1.0 / (1.0 + std::exp(-z))};
  if (q.slope > 0.0) {
    const double p = std::clamp(draw, 1e-300, 1.0 - 1e-16);
    const double Q = std::exp(q.slope * w * (z - std::log(p / (1.0 - p))));
    const bool reported = u(rng) < q.fraction;
    if (reported && Q >= jamflow::analysis::k_steady_Q_low && Q <= jamflow::analysis::k_steady_Q_high &&
        (Q > 1.0) == run.flows) {  // rounding at the threshold: keep the side
      run.Q = Q;
    }
  }
  return run;
}

Outcome run_search(std::mt19937_64& rng, double w, double ln_f50, double f_est, const jamflow::search::DesignOptions& o,
                   int workers, const std::vector<std::uint64_t>& pool, const SteadyQModel& q) {
  jamflow::search::SeriesRuns series;
  series.f_estimate = f_est;
  for (;;) {
    const auto round = jamflow::search::next_round(o, series, pool, workers);
    if (round.phase != jamflow::search::Phase::run) {
      Outcome out;
      out.converged = round.phase == jamflow::search::Phase::converged;
      out.runs = static_cast<int>(series.answered.size());
      out.half_width = round.estimate.half_width;
      out.steady_Q_runs = round.estimate.steady_Q_runs;
      out.covered =
          round.estimate.ok && std::log(round.estimate.ci_low) <= ln_f50 && ln_f50 <= std::log(round.estimate.ci_high);
      return out;
    }
    for (const auto& [f, seed] : round.runs) {
      series.answered.push_back(draw_run(rng, f, seed, ln_f50, w, q));
      series.seeds_used.push_back(seed);
    }
  }
}

// The fixed design: 8 forces over f_est/2 .. 2 f_est, a column of 8 fresh-seed runs at a time.
Outcome run_grid(std::mt19937_64& rng, double w, double ln_f50, double f_est, const jamflow::search::DesignOptions& o,
                 const SteadyQModel& q) {
  std::vector<SampleRun> runs;
  std::uint64_t seed = 0;
  const auto prior = jamflow::analysis::prior_around(f_est, o.f_min, o.f_max);
  for (;;) {
    for (int k = 0; k < 8; ++k) {
      const double ln_f = std::log(f_est / 2.0) + std::log(4.0) * k / 7.0;
      runs.push_back(draw_run(rng, std::exp(ln_f), ++seed, ln_f50, w, q));
    }
    const auto e = jamflow::analysis::estimate_f50(runs, prior);
    const bool met = e.ok && e.bounded && e.half_width <= o.ci;
    if (met || static_cast<int>(runs.size()) >= 4 * o.max_jobs) {
      Outcome out;
      out.converged = met;
      out.runs = static_cast<int>(runs.size());
      out.half_width = e.half_width;
      out.covered = e.ok && std::log(e.ci_low) <= ln_f50 && ln_f50 <= std::log(e.ci_high);
      return out;
    }
  }
}

std::vector<double> parse_list(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::stod(item));
  return out;
}

double median(std::vector<int> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  int searches = 1000, workers = 2;
  std::uint64_t seed = 1;
  double offset = 0.5;
  bool grid = false;
  SteadyQModel q;
  std::vector<double> widths{0.02, 0.05, 0.1, 0.15, 0.2};
  jamflow::search::DesignOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", arg.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--searches")
      searches = std::stoi(value());
    else if (arg == "--ci")
      options.ci = std::stod(value());
    else if (arg == "--max-jobs")
      options.max_jobs = std::stoi(value());
    else if (arg == "--workers")
      workers = std::stoi(value());
    else if (arg == "--w")
      widths = parse_list(value());
    else if (arg == "--seed")
      seed = std::stoull(value());
    else if (arg == "--offset")
      offset = std::stod(value());
    else if (arg == "--grid")
      grid = true;
    else if (arg == "--w-low")
      options.w_low = std::stod(value());
    else if (arg == "--Q-slope")
      q.slope = std::stod(value());
    else if (arg == "--Q-fraction")
      q.fraction = std::stod(value());
    else {
      std::fprintf(stderr, "unknown argument %s (see the comment at the top of bench/f50_coverage.cpp)\n", arg.c_str());
      return 2;
    }
  }
  jamflow::search::validate(options);
  std::vector<std::uint64_t> pool(static_cast<std::size_t>(4 * options.max_jobs));
  for (std::size_t k = 0; k < pool.size(); ++k) pool[k] = k + 1;
  std::printf(
      "# f50_coverage: %d searches per w, ci %.3g, max_jobs %d, %d workers, prior centre off by exp(U(-%.2g, %.2g)), "
      "seed %llu, w_low %.3g, Q slope %.3g, Q fraction %.3g\n",
      searches, options.ci, options.max_jobs, workers, offset, offset, static_cast<unsigned long long>(seed),
      options.w_low, q.slope, q.fraction);
  std::printf("%-6s %-9s %-10s %-12s %-10s %-10s %-10s %-12s %-8s%s\n", "w", "covered", "converged", "conv_covered",
              "runs_mean", "runs_med", "conv_runs", "half_width", "Q_runs",
              grid ? "  grid_covered grid_runs_mean ratio" : "");
  for (double w : widths) {
    std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(w * 1e6));
    std::uniform_real_distribution<double> shift(-offset, offset);
    int covered = 0, converged = 0, converged_covered = 0, grid_covered = 0;
    double half_width_sum = 0.0, grid_runs = 0.0, converged_runs = 0.0, q_runs = 0.0;
    std::vector<int> runs;
    for (int s = 0; s < searches; ++s) {
      const double f_est = 1e-4;
      const double ln_f50 = std::log(f_est) + shift(rng);
      const auto out = run_search(rng, w, ln_f50, f_est, options, workers, pool, q);
      covered += out.covered;
      converged += out.converged;
      converged_runs += out.converged ? out.runs : 0;
      q_runs += out.steady_Q_runs;
      converged_covered += out.converged && out.covered;
      half_width_sum += out.half_width;
      runs.push_back(out.runs);
      if (grid) {
        const auto g = run_grid(rng, w, ln_f50, f_est, options, q);
        grid_covered += g.covered;
        grid_runs += g.runs;
      }
    }
    double mean_runs = 0.0;
    for (int r : runs) mean_runs += r;
    mean_runs /= searches;
    std::printf("%-6.3g %-9.3f %-10.3f %-12.3f %-10.1f %-10.1f %-10.1f %-12.3f %-8.1f", w,
                static_cast<double>(covered) / searches, static_cast<double>(converged) / searches,
                converged > 0 ? static_cast<double>(converged_covered) / converged : 0.0, mean_runs, median(runs),
                converged > 0 ? converged_runs / converged : 0.0, half_width_sum / searches, q_runs / searches);
    if (grid) {
      std::printf("  %-12.3f %-14.1f %.2f", static_cast<double>(grid_covered) / searches, grid_runs / searches,
                  grid_runs / searches / mean_runs);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}
