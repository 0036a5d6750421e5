// Replicas of a bracket end: how often runs at (almost) the same force flow.
//
// Near f_c the run at one force is one sample of a chaotic trajectory: rerun with f moved by one
// unit in the last place, it answers the other side of Q_th about half the time at H = 50-100
// (docs/records/time-to-answer-notebook/notebook.md, "coin flips at f_c"). The fraction of replicas that flow, with its
// binomial interval, says how far a bracket end can be trusted.
#pragma once

namespace jamflow::analysis {

// k flowing runs out of n, the fraction k/n and its 95 % Wilson score interval
// (E. B. Wilson, J. Am. Stat. Assoc. 22, 209 (1927)):
//   (p + z^2/2n -+ z sqrt(p(1 - p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.96,
// which, unlike the normal approximation, stays inside [0, 1] and is not empty at k = 0 or n.
struct FlowingFraction {
  int runs = 0;
  int flowing = 0;
  double fraction = 0.0;         // flowing / runs; 0 when runs = 0
  double low = 0.0, high = 1.0;  // the 95 % interval; [0, 1] when runs = 0
};

// Throws std::invalid_argument unless 0 <= flowing <= runs.
FlowingFraction flowing_fraction(int flowing, int runs);

}  // namespace jamflow::analysis
