// SIGTERM / SIGINT turned into a flag that long loops poll.
#pragma once

namespace jamflow::worker {

// Installs handlers for SIGTERM and SIGINT that set the flag (idempotent).
void install_shutdown_handlers();
bool shutdown_requested();
// Which signal set it (0 when none).
int shutdown_signal();

}  // namespace jamflow::worker
