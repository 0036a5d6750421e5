// N processes (fork, as jamflow-worker's supervisor does) write M lines each to one stderr.
#include "jamflow/common/log.hpp"
#include <sys/wait.h>
#include <unistd.h>
#include <cstdlib>
#include <string>
int main(int argc, char** argv) {
  const int procs = std::atoi(argv[1]), lines = std::atoi(argv[2]), width = std::atoi(argv[3]);
  jamflow::common::log_info("start");  // the logger exists before the fork, as in supervise()
  for (int p = 0; p < procs; ++p) {
    if (fork() == 0) {
      const std::string body(static_cast<std::size_t>(width), static_cast<char>('a' + p));
      for (int i = 0; i < lines; ++i) jamflow::common::log_info("worker=%d line=%d %s end", p, i, body.c_str());
      _exit(0);
    }
  }
  while (wait(nullptr) > 0) {}
}
