// Why a short spin: libgomp's default lets a thread that reaches a barrier spin 300000 times
// (some ms) before it sleeps. On a shared node, where the other core runs another worker or a
// compiler, the thread it waits for has been taken off its core and the spinning takes the core it
// needs: two threads then ran 12x slower than passive on (200, 400) at load 10. Passive (sleep at
// once) has the opposite fault on a quiet host: every region and barrier of a step costs a futex
// sleep and wake (10-20 us on a KVM guest), and two threads ran slower than one on (100, 100),
// 0.82x, the case of a worker that lends an idle sibling's core. 300 spins (some us) gave 1.41x
// there (libgomp's default 1.38x) and, with the other core busy, 0.52x against passive's 0.64x
// (docs/records/kernel-2026-12-25b, bench/thread-policies).
//
// Why an exec: libgomp reads the policy in its initialiser, before main(), and glibc sets up the
// environment only after an executable's .preinit_array has run (a setenv there is overwritten),
// so the only way to change what libgomp reads is to start again with the variable set.
#include "openmp_wait_default.hpp"

#include <unistd.h>

#include <cstdlib>

namespace jamflow::worker {

void use_short_openmp_spin_unless_set(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  if (setenv("GOMP_SPINCOUNT", k_worker_spin_count, 0) != 0) return;
  execv("/proc/self/exe", argv);  // returns only on failure: run on with libgomp's default
}

}  // namespace jamflow::worker
