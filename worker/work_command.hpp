// `jamflow-worker work`: serve the SQLite job queue (see work_command.cpp).
#pragma once

#include <CLI/CLI.hpp>

namespace jamflow::worker {

// Registers the `work` verb on the app.
void add_work_command(CLI::App& app);
// Runs it when it was the verb parsed; returns its exit code (or 2 when no verb matched).
int run_work_command_if_parsed(CLI::App& app);

}  // namespace jamflow::worker
