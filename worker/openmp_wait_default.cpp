// Why passive: libgomp's default lets a thread that reaches a barrier spin for about 3 ms before
// it sleeps. On a shared node, where the other core runs another worker or a compiler (and a
// worker lends idle siblings' cores to big scenes, docs/queue.md), the thread it waits for has
// been taken off its core and the spinning takes the core it needs: two threads then ran 12x
// slower than with OMP_WAIT_POLICY=PASSIVE on (200, 400), and a two-thread checkpoint test took
// 2.5 s active against 1.3 s passive even on a quiet host (docs/performance.md, "Two threads").
//
// Why an exec: libgomp reads the policy in its initialiser, before main(), and glibc sets up the
// environment only after an executable's .preinit_array has run (a setenv there is overwritten),
// so the only way to change what libgomp reads is to start again with the variable set.
#include "openmp_wait_default.hpp"

#include <unistd.h>

#include <cstdlib>

namespace jamflow::worker {

void use_passive_openmp_wait_unless_set(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  if (setenv("OMP_WAIT_POLICY", "PASSIVE", 0) != 0) return;
  execv("/proc/self/exe", argv);  // returns only on failure: run on with libgomp's default
}

}  // namespace jamflow::worker
