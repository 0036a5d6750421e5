// A thread logs without pause while the main thread forks children that each log one line and exit.
// A child that inherits a held logger lock never finishes; the parent counts children that did not
// exit within 2 s.
#include "jamflow/common/log.hpp"
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
int main(int argc, char** argv) {
  const int forks = std::atoi(argv[1]);
  std::atomic<bool> stop{false};
  std::thread chatter([&] { while (!stop) jamflow::common::log_info("chatter"); });
  int hung = 0;
  for (int i = 0; i < forks; ++i) {
    const pid_t pid = fork();
    if (pid == 0) { jamflow::common::log_info("child %d", i); _exit(0); }
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) { ++hung; kill(pid, SIGKILL); waitpid(pid, &status, 0); break; }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  stop = true; chatter.join();
  std::fprintf(stdout, "forks=%d hung=%d\n", forks, hung);
}
