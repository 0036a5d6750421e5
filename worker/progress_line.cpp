// Progress formatting.
#include "progress_line.hpp"

#include <unistd.h>

#include <string>

namespace jamflow::worker {

ProgressLine::ProgressLine(std::FILE* stream)
    : m_stream(stream), m_terminal(::isatty(::fileno(stream)) == 1), m_last(std::chrono::steady_clock::now()) {}

ProgressLine::~ProgressLine() { finish(); }

void ProgressLine::update(const Progress& p) {
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - m_last).count();
  if (since < (m_terminal ? 0.5 : 60.0)) return;
  m_last = now;
  const double time_left = p.phase == Phase::produce ? p.max_time - p.production_time : p.max_time;
  char line[256];
  std::snprintf(line, sizeof line, "%-8s t=%-10.1f Q=%-11.4g particle-steps/s=%-9.3g time left to cap=%.0f",
                phase_name(p.phase), p.phase_time, p.phase == Phase::produce ? p.Q_estimate : 0.0,
                p.particle_steps_per_s, time_left);
  if (m_terminal) {
    std::fprintf(m_stream, "\r\033[K%s", line);
    m_dirty = true;
  } else {
    std::fprintf(m_stream, "%s\n", line);
  }
  std::fflush(m_stream);
}

void ProgressLine::finish() {
  if (m_dirty) {
    std::fprintf(m_stream, "\n");
    m_dirty = false;
  }
}

}  // namespace jamflow::worker
