// jamflow-worker: forwards to the testable entry point.
#include "worker_cli.hpp"

int main(int argc, char** argv) { return jamflow::worker::run(argc, argv); }
