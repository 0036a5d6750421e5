// The contact force law: a linear spring-dashpot on the normal overlap, nothing tangential.
#pragma once

namespace jamflow {

// Paper, Eq. (Force): F_ij = -(k u_ij + eta v_ij) Theta(d_ij - r_ij) n_ij, with the overlap
// u = r_ij - d_ij (negative in contact), v = du/dt = (r_ij . v_ij) / r_ij and n_ij = r_ij / r_ij.
// eta is constant (not a coefficient of restitution), as in the paper.
//
// Taken literally, the dashpot makes the force slightly attractive while a pair separates fast
// (u < 0 with eta v > -k u). This is the paper's formula and what LAMMPS computes
// (pair granular, hooke with `damping velocity`); we keep it.
struct LinearSpringDashpot {
  double k = 1.0;
  double eta = 1.0;

  // Normal force magnitude along n_ij on particle i (positive pushes i away from j).
  double normal_force(double overlap, double normal_velocity) const { return -(k * overlap + eta * normal_velocity); }
  // Elastic energy of a contact, k u^2 / 2 (the dashpot stores none).
  double energy(double overlap) const { return 0.5 * k * overlap * overlap; }
};

}  // namespace jamflow
