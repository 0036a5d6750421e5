// Async-signal-safe shutdown flag.
#include "shutdown_signal.hpp"

#include <csignal>

namespace jamflow::worker {

namespace {
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_shutdown_signal(int signal_number) { g_signal = signal_number; }
}  // namespace

void install_shutdown_handlers() {
  struct sigaction action {};
  action.sa_handler = on_shutdown_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
}

bool shutdown_requested() { return g_signal != 0; }
int shutdown_signal() { return g_signal; }

}  // namespace jamflow::worker
