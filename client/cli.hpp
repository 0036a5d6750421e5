// The `jamflow` command line: verbs over the jamflow-server HTTP API.
#pragma once

#include <iosfwd>

namespace jamflow::client {

// Parses argv, runs one verb and returns the exit status (see ExitCode in api_client.hpp).
// Results go to `out`; failures are one line "jamflow: ..." on `err`, never an exception.
int run(int argc, char** argv, std::ostream& out, std::ostream& err);
// The same on std::cout and std::cerr.
int run(int argc, char** argv);

}  // namespace jamflow::client
