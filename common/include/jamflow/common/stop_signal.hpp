// SIGTERM / SIGINT turned into a flag that loops poll: the one handler of jamflow-server and
// jamflow-worker.
#pragma once

namespace jamflow::common {

// Installs handlers for SIGTERM and SIGINT that only record the signal (async-signal-safe;
// idempotent). Without SA_RESTART, so blocking calls return EINTR and loops see the flag soon.
void install_stop_handlers();
bool stop_requested();
// Which signal set the flag (0 when none).
int stop_signal();

}  // namespace jamflow::common
