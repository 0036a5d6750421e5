// Two-disk collisions: the restitution coefficient of the linear spring-dashpot.
#include <cmath>
#include <iostream>
#include <numbers>

#include <gtest/gtest.h>

#include "jamflow/integrator.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

// Analytic restitution of a linear spring-dashpot (e.g. Schwager & Poeschel, Phys. Rev. E 78,
// 051304 (2008)): e = exp(-pi beta / sqrt(omega0^2 - beta^2)), omega0^2 = k / m_eff,
// beta = eta / (2 m_eff), m_eff = m1 m2 / (m1 + m2).
double analytic_restitution(double d1, double d2, double eta) {
  const double m1 = disk_mass(d1), m2 = disk_mass(d2);
  const double m_eff = m1 * m2 / (m1 + m2);
  const double omega0_sq = 1.0 / m_eff;
  const double beta = eta / (2.0 * m_eff);
  return std::exp(-std::numbers::pi * beta / std::sqrt(omega0_sq - beta * beta));
}

// Head-on collision in the middle of a wide channel; returns -v_rel(after) / v_rel(before).
double simulated_restitution(double d1, double d2, double eta, double dt, double offset = 0.0123) {
  State state = testing::empty_state(2, 50.0, 50.0);
  const double contact = 0.5 * (d1 + d2);
  // The gap is not a multiple of the step travel, so the contact begins between steps.
  testing::set_disk(state, 0, d1, 25.0 - 0.5 * contact - offset, 0.0, 0.05);
  testing::set_disk(state, 1, d2, 25.0 + 0.5 * contact + offset, 0.0, -0.05);
  const double v_before = state.vx[0] - state.vx[1];
  VerletList list(0.3);
  list.rebuild(state);
  const LinearSpringDashpot law{1.0, eta};
  compute_forces(state, list, law, 0.0);
  bool touched = false;
  for (int step = 0; step < 200000; ++step) {
    velocity_verlet_step(state, list, law, 0.0, dt);
    const double gap = std::abs(state.x[1] - state.x[0]) - contact;
    if (gap < 0) touched = true;
    if (touched && gap > 0.01) break;
  }
  EXPECT_TRUE(touched);
  return -(state.vx[0] - state.vx[1]) / v_before;
}

// The error of e depends on where between two steps the contact begins; it is averaged over
// eight such phases.
double mean_restitution_error(double d1, double d2, double dt) {
  const double exact = analytic_restitution(d1, d2, 1.0);
  double sum = 0.0;
  for (int phase = 0; phase < 8; ++phase) {
    const double offset = 0.01 + phase * dt * 0.1 / 8.0 / 2.0;  // the pair closes at 0.1 per unit time
    sum += std::abs(simulated_restitution(d1, d2, 1.0, dt, offset) - exact) / exact;
  }
  return sum / 8.0;
}

TEST(Contact, RestitutionMatchesAnalyticAndConvergesFirstOrder) {
  const double diameters[][2] = {{1.0, 1.0}, {1.0, 1.4}, {1.4, 1.4}};
  for (const auto& pair : diameters) {
    const double error_coarse = mean_restitution_error(pair[0], pair[1], 0.05);
    const double error_mid = mean_restitution_error(pair[0], pair[1], 0.0125);
    const double error_fine = mean_restitution_error(pair[0], pair[1], 0.003125);
    std::cout << "restitution " << pair[0] << "-" << pair[1] << ": analytic "
              << analytic_restitution(pair[0], pair[1], 1.0) << ", mean relative error " << error_coarse
              << " at dt 0.05, " << error_mid << " at 0.0125, " << error_fine << " at 0.003125\n";
    // At dt = 0.05 the error is 7% to 17% of e for two small disks (e = 0.043 is small, so
    // that is 0.003 to 0.007 in e), depending on the phase; LAMMPS's velocity Verlet gives
    // about 7% for one phase.
    EXPECT_LT(error_coarse, 0.20);
    // The error falls with dt, towards first order (a factor 4 per factor 4 in dt) once
    // dt is well below the contact time.
    EXPECT_LT(error_mid, error_coarse / 1.8);
    EXPECT_LT(error_fine, error_mid / 2.5);
    EXPECT_LT(error_fine, 0.015);
  }
}

TEST(Contact, NoDampingGivesElasticBounce) {
  const double e = simulated_restitution(1.0, 1.4, 0.0, 0.01);
  EXPECT_NEAR(e, 1.0, 1e-3);
}

}  // namespace
}  // namespace jamflow
