// The relaxation phase: the disks grown in stages and FIRE-relaxed at f = 0, the pressure of the
// relaxed packing, and the end of a static run.
#include <algorithm>
#include <cmath>

#include "jamflow/simulation.hpp"

namespace jamflow {

// Relaxation grows the disks from 60% of their diameters in five stages, relaxing with FIRE
// after each: starting from full size, a uniform random placement at phi0 ~ 0.85 has overlaps
// so deep that FIRE can push disks through the plates. Intermediate stages only need the
// deep overlaps gone (max |F| < 1e-5); the last one converges to max |F| < 1e-9.
namespace {
constexpr std::int64_t k_fire_iterations_per_hook = 100;
constexpr std::int32_t k_growth_stages = 5;
double growth_scale(std::int32_t stage) { return 0.6 + 0.1 * stage; }
}  // namespace

void Simulation::apply_growth_stage() {
  const double scale = growth_scale(m_growth_stage);
  for (std::size_t i = 0; i < m_state.size(); ++i) {
    // The mass (d^2) is never scaled, so it gives back the true diameter.
    m_state.radius[i] = scale * 0.5 * std::sqrt(m_state.mass[i]);
  }
  m_list.rebuild(m_state);
  compute_forces(m_state, m_list, LinearSpringDashpot{1.0, 0.0}, 0.0);
  m_fire = FireState{};
  m_fire.dt = m_scene.dt;
  m_fire.alpha = FireParameters{}.alpha_start;
}

bool Simulation::advance_relax(const ProgressHook& hook) {
  const LinearSpringDashpot elastic{1.0, 0.0};
  while (true) {
    const bool last_stage = m_growth_stage == k_growth_stages - 1;
    const FireParameters parameters{
        .dt_start = m_scene.dt, .dt_max = 5.0 * m_scene.dt, .force_tolerance = last_stage ? 1e-9 : 1e-5};
    const std::int64_t stage_cap =
        relaxation_ends_run() ? m_scene.stop->relaxation_cap() : k_default_fire_max_iterations;
    const std::int64_t cap = last_stage ? stage_cap : stage_cap / 10;
    while (!m_fire.converged && m_fire.iterations < cap) {
      const std::int64_t before = m_fire.iterations;
      fire_relax(m_state, m_list, elastic, parameters, m_fire,
                 std::min(k_fire_iterations_per_hook, cap - m_fire.iterations));
      m_relax_iterations += m_fire.iterations - before;
      m_particle_steps += (m_fire.iterations - before) * static_cast<std::int64_t>(m_state.size());
      if (!std::isfinite(m_fire.max_force)) {
        fail("relaxation_force", m_fire.max_force, 0.0);
        return true;
      }
      if (!m_fire.converged && hook && !hook(progress())) return false;
    }
    if (last_stage) break;
    ++m_growth_stage;
    apply_growth_stage();
  }
  measure_relaxed_packing();
  if (m_phase == Phase::done) return true;
  if (relaxation_ends_run()) {
    finish(StopReason::relaxed);
    return true;
  }
  // With no preparation flow the prepare phase is empty: it ends at once, at the same point
  // where a prepared checkpoint is taken.
  start_phase(Phase::prepare);
  return true;
}

bool Simulation::relaxation_ends_run() const {
  return is_static() && (!m_scene.stop->relaxes_after_preparation() || m_steps > 0 ||
                         std::llround(m_scene.prep_time / m_scene.dt) == 0);
}

// Velocities zeroed, the plate and virial pressures of the relaxed packing (O'Hern's Pi(phi)
// protocol), and the plate-escape check.
void Simulation::measure_relaxed_packing() {
  const LinearSpringDashpot elastic{1.0, 0.0};
  std::fill(m_state.vx.begin(), m_state.vx.end(), 0.0);
  std::fill(m_state.vz.begin(), m_state.vz.end(), 0.0);
  ProfileSums scratch;
  scratch.resize(m_binning.bins());
  StressObserver observer{&m_state, &m_binning, &scratch};
  const PlateTally tally = compute_forces(m_state, m_list, elastic, 0.0, observer);
  m_relaxed_plate_pressure = plate_pressure(tally, m_state.channel.L);
  m_relaxed_virial_pressure = virial_pressure(observer.virial, m_state.channel.L, m_state.channel.H);
  const double half_height = m_state.channel.half_height();
  for (std::size_t i = 0; i < m_state.size(); ++i) {
    const double escape = std::abs(m_state.z[i]) - half_height;
    if (!(escape < StabilityLimits::max_plate_escape)) {
      fail("plate_escape", escape, StabilityLimits::max_plate_escape);
      return;
    }
  }
}

}  // namespace jamflow
