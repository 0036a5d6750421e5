// Exponential backoff with jitter for a queue that cannot answer now (busy database, server
// unreachable): waits 0.5 s, 1 s, 2 s ... up to a cap, each wait drawn uniformly from
// [wait/2, wait], so that many pilots cut off together do not come back in lockstep.
#pragma once

#include <random>

namespace jamflow::worker {

class Backoff {
 public:
  explicit Backoff(double first_s = 0.5, double cap_s = 30.0);
  // The next wait in seconds (grows until the cap).
  double next();
  void reset();

 private:
  double m_first_s, m_cap_s, m_current_s;
  std::mt19937_64 m_random;
};

}  // namespace jamflow::worker
