// What one core of this machine can do at most, for bench/vs-lammps's estimate of how far the
// kernel is from the physical limit: a STREAM-like triad a = b + s c over a working set of
// BYTES (the kernel's own footprint, so the bandwidth is that of the cache level the kernel
// runs from), independent FMA chains, and independent 1/sqrt chains (the pair loop's sqrt and
// division). Each is measured with the instruction set of the kernel path in use (the same
// vector width the kernel has), best of several repetitions. Prints one JSON line.
//
// Usage: machine_limits BYTES
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "jamflow/kernel_path.hpp"

namespace {

using Clock = std::chrono::steady_clock;

// Best seconds per call of `work` over repetitions of at least 20 ms each.
template <class Work> double best_seconds(Work&& work) {
  double best = 1e30;
  for (int repetition = 0; repetition < 7; ++repetition) {
    long calls = 0;
    const auto start = Clock::now();
    double seconds = 0;
    do {
      work();
      ++calls;
      seconds = std::chrono::duration<double>(Clock::now() - start).count();
    } while (seconds < 0.02);
    best = std::min(best, seconds / static_cast<double>(calls));
  }
  return best;
}

using Vec8 = double __attribute__((vector_size(64)));
// Independent chains: 12 vector registers' worth on every path (enough to cover FMA latency x
// ports, few enough not to spill): 12 Vec8 in AVX-512 registers, 6 (in 12 halves) with AVX2,
// 3 (in 12 quarters) with SSE2.
constexpr long k_rounds = 4096;
// Rounds of the square-root and division chains, each round far slower than an FMA round.
constexpr long k_sqrt_rounds = k_rounds / 16;

#define JAMFLOW_LIMIT_KERNELS(SUFFIX, TARGET, CHAINS)                                                                  \
  __attribute__((target(TARGET))) void triad_##SUFFIX(double* a, const double* b, const double* c, std::size_t n,      \
                                                      double s) {                                                      \
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];                                                        \
  }                                                                                                                    \
  __attribute__((target(TARGET))) double fma_##SUFFIX(double seed) {                                                   \
    Vec8 acc[(CHAINS)];                                                                                                \
    for (int c = 0; c < (CHAINS); ++c) acc[c] = Vec8{} + seed * (c + 1);                                               \
    const Vec8 m = Vec8{} + 0.999999, add = Vec8{} + 1e-7;                                                             \
    for (long r = 0; r < k_rounds; ++r) {                                                                              \
      for (int c = 0; c < (CHAINS); ++c) acc[c] = acc[c] * m + add;                                                    \
    }                                                                                                                  \
    double total = 0;                                                                                                  \
    for (int c = 0; c < (CHAINS); ++c) total += acc[c][0] + acc[c][7];                                                 \
    return total;                                                                                                      \
  }                                                                                                                    \
  __attribute__((target(TARGET))) double sqrt_div_##SUFFIX(double seed) {                                              \
    Vec8 acc[(CHAINS)];                                                                                                \
    for (int c = 0; c < (CHAINS); ++c) acc[c] = Vec8{} + seed * (c + 1);                                               \
    for (long r = 0; r < k_sqrt_rounds; ++r) {                                                                         \
      for (int c = 0; c < (CHAINS); ++c) {                                                                             \
        for (int l = 0; l < 8; ++l) acc[c][l] = 1.0 / __builtin_sqrt(acc[c][l] + 1.5);                                 \
      }                                                                                                                \
    }                                                                                                                  \
    double total = 0;                                                                                                  \
    for (int c = 0; c < (CHAINS); ++c) total += acc[c][0] + acc[c][7];                                                 \
    return total;                                                                                                      \
  }

JAMFLOW_LIMIT_KERNELS(generic, "arch=x86-64", 3)
JAMFLOW_LIMIT_KERNELS(avx2, "arch=x86-64-v3", 6)
JAMFLOW_LIMIT_KERNELS(avx512, "arch=x86-64-v4,prefer-vector-width=512", 12)

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 || std::atof(argv[1]) < 1024) {
    std::fprintf(stderr, "usage: machine_limits BYTES   (the working set of the triad, at least 1024)\n");
    return 2;
  }
  const jamflow::KernelPath path = jamflow::kernel_path();
  const bool wide = path == jamflow::KernelPath::avx512 || path == jamflow::KernelPath::native;
  const bool avx2 = path == jamflow::KernelPath::avx2;
  const std::size_t n = std::max<std::size_t>(128, static_cast<std::size_t>(std::atof(argv[1])) / (3 * sizeof(double)));
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  volatile double sink = 0;
  const auto triad = [&] {
    if (wide)
      triad_avx512(a.data(), b.data(), c.data(), n, 0.5);
    else if (avx2)
      triad_avx2(a.data(), b.data(), c.data(), n, 0.5);
    else
      triad_generic(a.data(), b.data(), c.data(), n, 0.5);
    sink = sink + a[n / 2];
  };
  const double triad_seconds = best_seconds(triad);
  const double fma_seconds = best_seconds([&] {
    sink = sink + (wide ? fma_avx512(1.0) : avx2 ? fma_avx2(1.0) : fma_generic(1.0));
  });
  const double sqrt_seconds = best_seconds([&] {
    sink = sink + (wide ? sqrt_div_avx512(1.0) : avx2 ? sqrt_div_avx2(1.0) : sqrt_div_generic(1.0));
  });
  // Lane operations: an FMA is one (the kernel's adds, multiplies, compares and selects are one
  // each on the same ports); without FMA (generic) the chain is a multiply and an add.
  const int chains = wide ? 12 : avx2 ? 6 : 3;
  const double fma_ops = static_cast<double>(k_rounds) * chains * 8 * (wide || avx2 ? 1 : 2);
  const double sqrt_ops = static_cast<double>(k_sqrt_rounds) * chains * 8;  // lane sqrt + division pairs
  std::printf("{\"kernel_path\": \"%s\", \"triad_bytes\": %zu, \"triad_bytes_per_s\": %.4g, "
              "\"lane_ops_per_s\": %.4g, \"sqrt_div_per_s\": %.4g}\n",
              jamflow::kernel_path_name(path), 3 * n * sizeof(double), 3.0 * n * sizeof(double) / triad_seconds,
              fma_ops / fma_seconds, sqrt_ops / sqrt_seconds);
  return 0;
}
