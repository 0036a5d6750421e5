// jamflow-server: forwards to the testable entry point.
#include "jamflow/http/server.hpp"

int main(int argc, char** argv) { return jamflow::http::run(argc, argv); }
