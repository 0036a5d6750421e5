// Placeholder `work` verb for builds without the job store: says so and exits 2.
#include <cstdio>

#include "work_command.hpp"
#include "worker_cli.hpp"

namespace jamflow::worker {

void add_work_command(CLI::App&) {}
int run_work_command_if_parsed(CLI::App&) {
  std::fprintf(stderr, "error: this build has no job store; the `work` verb is unavailable\n");
  return k_exit_invalid;
}

}  // namespace jamflow::worker
