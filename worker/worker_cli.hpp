// The worker's command line: verbs `run`, `export` (and `work` where the store is built).
#pragma once

namespace jamflow::worker {

// Exit codes shared by every verb.
inline constexpr int k_exit_ok = 0;
inline constexpr int k_exit_failure = 1;      // I/O and other runtime failures
inline constexpr int k_exit_invalid = 2;      // invalid scene or arguments
inline constexpr int k_exit_unstable = 3;     // the run went numerically unstable
inline constexpr int k_exit_checkpoint = 4;   // a damaged or mismatched checkpoint was refused
inline constexpr int k_exit_interrupted = 5;  // stopped by SIGTERM/SIGINT after checkpointing

int run(int argc, char** argv);

}  // namespace jamflow::worker
