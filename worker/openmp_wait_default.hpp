#pragma once
// The OpenMP wait policy a jamflow-worker process gets when its user sets none: a short spin.

namespace jamflow::worker {

// If neither OMP_WAIT_POLICY nor GOMP_SPINCOUNT is set, sets GOMP_SPINCOUNT to
// k_worker_spin_count and replaces the process image with itself (same pid, argv and file descriptors), so that
// libgomp, which reads the policy once before main(), reads it. Returns if a policy is set already or the exec fails
// (the process then runs with libgomp's default). Call first thing in main().
void use_short_openmp_spin_unless_set(char** argv);

// Spins of a thread waiting at a barrier before it sleeps (libgomp's own default: 300000).
inline constexpr const char* k_worker_spin_count = "300";

}  // namespace jamflow::worker
