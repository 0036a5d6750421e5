// The periodic channel: period L along x, rough plates at z = +-H/2.
#pragma once

namespace jamflow {

struct Channel {
  double L = 0.0;  // period along x; an integer, so the plate lattice is periodic
  double H = 0.0;  // plate separation

  double half_height() const { return 0.5 * H; }

  // Minimum image of a separation along x. Valid for |dx| < 1.5 L, which holds for any pair
  // of positions wrapped into [0, L) at the last neighbour rebuild that have since moved less
  // than L/4.
  double minimum_image_x(double dx) const {
    if (dx > 0.5 * L) return dx - L;
    if (dx < -0.5 * L) return dx + L;
    return dx;
  }

  // Wraps x into [0, L).
  double wrap_x(double x) const {
    if (x >= L) x -= L;
    if (x < 0.0) x += L;
    if (x >= L || x < 0.0) {  // far outside: only reachable from a state that already blew up
      x -= L * static_cast<double>(static_cast<long long>(x / L));
      if (x < 0.0) x += L;
      if (x >= L) x = 0.0;
    }
    return x;
  }
};

}  // namespace jamflow
