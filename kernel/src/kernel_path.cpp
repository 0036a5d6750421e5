// Run-time choice of the step kernels' instruction-set path (the paths compiled are named by
// kernel/CMakeLists.txt through JAMFLOW_STEP_KERNELS_<PATH> definitions).
#include "jamflow/kernel_path.hpp"

#include <atomic>
#include <cstdlib>
#include <stdexcept>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "step_kernels.hpp"

namespace jamflow {

namespace {

const step_kernels::Kernels* compiled_kernels(KernelPath path) {
  switch (path) {
#if defined(JAMFLOW_STEP_KERNELS_GENERIC)
    case KernelPath::generic: return &step_kernels::generic_kernels;
#endif
#if defined(JAMFLOW_STEP_KERNELS_AVX2)
    case KernelPath::avx2: return &step_kernels::avx2_kernels;
#endif
#if defined(JAMFLOW_STEP_KERNELS_AVX512)
    case KernelPath::avx512: return &step_kernels::avx512_kernels;
#endif
#if defined(JAMFLOW_STEP_KERNELS_NATIVE)
    case KernelPath::native: return &step_kernels::native_kernels;
#endif
    default: return nullptr;
  }
}

#if defined(__x86_64__) || defined(__i386__)
// MOVBE (part of x86-64-v3) from CPUID leaf 1, ECX bit 22: clang before 15 has no "movbe" for
// __builtin_cpu_supports.
bool cpu_has_movbe() {
  unsigned int eax = 0, ebx = 0, ecx = 0, edx = 0;
  return __get_cpuid(1, &eax, &ebx, &ecx, &edx) != 0 && (ecx & bit_MOVBE) != 0;
}
#endif

bool cpu_runs(KernelPath path) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  switch (path) {
    case KernelPath::generic:
    case KernelPath::native: return true;  // native: built for this machine, assumed run here
    case KernelPath::avx2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi") &&
             __builtin_cpu_supports("bmi2") && cpu_has_movbe();
    case KernelPath::avx512:
      return cpu_runs(KernelPath::avx2) && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
  }
  return false;
#else
  return path == KernelPath::generic || path == KernelPath::native;
#endif
}

std::string allowed_paths() {
  std::string text;
  for (const KernelPath path : supported_kernel_paths()) {
    if (!text.empty()) text += ", ";
    text += kernel_path_name(path);
  }
  return text;
}

std::atomic<const step_kernels::Kernels*> g_active{nullptr};

const step_kernels::Kernels& choose() {
  const step_kernels::Kernels* kernels = nullptr;
  if (const char* forced = std::getenv("JAMFLOW_KERNEL_PATH"); forced != nullptr && *forced != '\0') {
    kernels = compiled_kernels(parse_kernel_path(forced, "JAMFLOW_KERNEL_PATH"));
  } else {
    kernels = compiled_kernels(supported_kernel_paths().back());
  }
  const step_kernels::Kernels* expected = nullptr;
  // Two threads choosing at once choose the same; the first one's pointer stays.
  g_active.compare_exchange_strong(expected, kernels);
  return *g_active.load();
}

}  // namespace

const char* kernel_path_name(KernelPath path) {
  switch (path) {
    case KernelPath::generic: return "generic";
    case KernelPath::avx2: return "avx2";
    case KernelPath::avx512: return "avx512";
    case KernelPath::native: return "native";
  }
  return "unknown";
}

std::vector<KernelPath> compiled_kernel_paths() {
  std::vector<KernelPath> paths;
  for (const KernelPath path : {KernelPath::generic, KernelPath::avx2, KernelPath::avx512, KernelPath::native}) {
    if (compiled_kernels(path) != nullptr) paths.push_back(path);
  }
  return paths;
}

std::vector<KernelPath> supported_kernel_paths() {
  std::vector<KernelPath> paths;
  for (const KernelPath path : compiled_kernel_paths()) {
    if (cpu_runs(path)) paths.push_back(path);
  }
  return paths;
}

KernelPath parse_kernel_path(std::string_view text, std::string_view what) {
  for (const KernelPath path : supported_kernel_paths()) {
    if (text == kernel_path_name(path)) return path;
  }
  throw std::invalid_argument(std::string(what) + " '" + std::string(text) +
                              "' is not a path this binary runs on this CPU; allowed: " + allowed_paths());
}

KernelPath kernel_path() {
  const std::string_view name = step_kernels::active().path;
  for (const KernelPath path : compiled_kernel_paths()) {
    if (name == kernel_path_name(path)) return path;
  }
  throw std::logic_error("step kernels of an unknown path are in use");
}

void set_kernel_path(KernelPath path) {
  if (compiled_kernels(path) == nullptr || !cpu_runs(path)) {
    throw std::invalid_argument(std::string("kernel path '") + kernel_path_name(path) +
                                "' is not a path this binary runs on this CPU; allowed: " + allowed_paths());
  }
  g_active.store(compiled_kernels(path));
}

namespace step_kernels {

const Kernels& active() {
  const Kernels* kernels = g_active.load(std::memory_order_acquire);
  return kernels != nullptr ? *kernels : choose();
}

}  // namespace step_kernels

}  // namespace jamflow
