// jamflow-worker: sets OpenMP's wait policy, then forwards to the testable entry point.
#include "openmp_wait_default.hpp"
#include "worker_cli.hpp"

int main(int argc, char** argv) {
  jamflow::worker::use_short_openmp_spin_unless_set(argv);
  return jamflow::worker::run(argc, argv);
}
