// The worker's names for the one stop-signal flag of common/ (shared with jamflow-server).
#include "shutdown_signal.hpp"

#include "jamflow/common/stop_signal.hpp"

namespace jamflow::worker {

void install_shutdown_handlers() { common::install_stop_handlers(); }
bool shutdown_requested() { return common::stop_requested(); }
int shutdown_signal() { return common::stop_signal(); }

}  // namespace jamflow::worker
