// Entry point of the `jamflow` CLI; all logic lives in jamflow_client_lib.
#include "cli.hpp"

int main(int argc, char** argv) { return jamflow::client::run(argc, argv); }
