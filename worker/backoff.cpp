// Exponential backoff with jitter (see backoff.hpp).
#include "backoff.hpp"

#include <algorithm>

namespace jamflow::worker {

Backoff::Backoff(double first_s, double cap_s)
    : m_first_s(first_s), m_cap_s(cap_s), m_current_s(first_s), m_random(std::random_device{}()) {}

double Backoff::next() {
  const double wait = m_current_s;
  m_current_s = std::min(m_cap_s, m_current_s * 2.0);
  return std::uniform_real_distribution<double>(wait / 2.0, wait)(m_random);
}

void Backoff::reset() { m_current_s = m_first_s; }

}  // namespace jamflow::worker
