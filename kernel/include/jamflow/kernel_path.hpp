// The instruction-set path of the per-step kernels (pair loop, slot sums, half-steps). The
// default build compiles them for several paths and picks, at the first step, the best one
// this CPU runs; the environment variable JAMFLOW_KERNEL_PATH or set_kernel_path choose
// another. Every path gives the same physics within round-off (each is bit-identical across
// thread counts); the path in use is recorded in a result's provenance.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace jamflow {

enum class KernelPath {
  generic,  // x86-64 baseline (SSE2), or whatever the target is off x86
  avx2,     // x86-64-v3: AVX2 and FMA
  avx512,   // x86-64-v4: AVX-512 F/BW/CD/DQ/VL
  native,   // the build machine's CPU (JAMFLOW_NATIVE=ON builds only this path)
};

const char* kernel_path_name(KernelPath path);
// The paths compiled into this binary, best last.
std::vector<KernelPath> compiled_kernel_paths();
// The compiled paths this CPU (and its operating system) runs, best last.
std::vector<KernelPath> supported_kernel_paths();
// The path in use: JAMFLOW_KERNEL_PATH if set (std::invalid_argument naming the variable and
// the paths allowed on this CPU if it names another), else the best supported path.
KernelPath kernel_path();
// Uses `path` from now on in this process; std::invalid_argument if this CPU cannot run it.
void set_kernel_path(KernelPath path);
// "generic", "avx2", "avx512" or "native"; std::invalid_argument naming `what` and the
// paths allowed on this CPU otherwise.
KernelPath parse_kernel_path(std::string_view text, std::string_view what = "kernel path");

}  // namespace jamflow
