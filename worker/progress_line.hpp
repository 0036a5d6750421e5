// Progress on stderr: a live line in a terminal, one plain line a minute otherwise.
#pragma once

#include <chrono>
#include <cstdio>

#include "jamflow/simulation.hpp"

namespace jamflow::worker {

class ProgressLine {
 public:
  explicit ProgressLine(std::FILE* stream);
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  // Prints when due: every 0.5 s in a terminal (redrawn in place), every 60 s otherwise.
  void update(const Progress& progress);
  void finish();

 private:
  std::FILE* m_stream;
  bool m_terminal;
  bool m_dirty = false;
  std::chrono::steady_clock::time_point m_last;
};

}  // namespace jamflow::worker
