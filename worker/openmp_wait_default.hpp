#pragma once
// The OpenMP wait policy a jamflow-worker process gets when its user sets none: passive.

namespace jamflow::worker {

// If neither OMP_WAIT_POLICY nor GOMP_SPINCOUNT is set, sets OMP_WAIT_POLICY=PASSIVE and
// replaces the process image with itself (same pid, argv and file descriptors), so that libgomp,
// which reads the policy once before main(), reads it. Returns if a policy is set already or the
// exec fails (the process then runs with libgomp's default). Call first thing in main().
void use_passive_openmp_wait_unless_set(char** argv);

}  // namespace jamflow::worker
