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
//
// Written once for any lane type: Lane = double for one contact, or a vector of doubles (a GCC
// vector type such as __m512d or __m256d, whose arithmetic operators act lane by lane) for the
// step kernels' SIMD paths, which build the law from the broadcast k and eta. always_inline:
// a step-kernel path's object file must not emit a copy of it that the linker could share
// with callers on other paths (step_kernels.hpp).
template <class Lane> struct BasicLinearSpringDashpot {
  Lane k = Lane{} + 1.0;
  Lane eta = Lane{} + 1.0;

  // Normal force magnitude along n_ij on particle i (positive pushes i away from j).
  [[gnu::always_inline]] Lane normal_force(Lane overlap, Lane normal_velocity) const {
    return -(k * overlap + eta * normal_velocity);
  }
  // Elastic energy of a contact, k u^2 / 2 (the dashpot stores none).
  [[gnu::always_inline]] Lane energy(Lane overlap) const { return 0.5 * k * overlap * overlap; }
};

using LinearSpringDashpot = BasicLinearSpringDashpot<double>;

}  // namespace jamflow
