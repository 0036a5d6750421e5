// The Simulation's entry points and run loop: construction, run (which hands each phase to
// relaxation_phase.cpp or flow_phases.cpp), progress, and starting from a prepared state or a
// checkpoint (whose contents are checkpoint_fields.cpp's).
#include "jamflow/simulation.hpp"

#include <algorithm>
#include <cmath>

#include "jamflow/checkpoint.hpp"
#include "jamflow/integrator.hpp"
#include "jamflow/memory_estimate.hpp"
#include "simulation_clock.hpp"

namespace jamflow {

namespace {
std::size_t profile_bins(double H) { return static_cast<std::size_t>(std::max(4.0, std::round(H))); }

// This build computes only its own physics version.
const Scene& computable(const Scene& scene) {
  if (scene.physics_version != k_physics_version) {
    throw SceneError("physics_version", "physics_version must be " + std::to_string(k_physics_version) +
                                            ", the physics this build computes, got " +
                                            std::to_string(scene.physics_version));
  }
  check_memory(scene);
  return scene;
}
}  // namespace

const char* phase_name(Phase phase) {
  switch (phase) {
    case Phase::relax: return "relax";
    case Phase::prepare: return "prepare";
    case Phase::produce: return "produce";
    case Phase::done: return "done";
  }
  return "unknown";
}

const char* stop_reason_name(StopReason reason) {
  switch (reason) {
    case StopReason::none: return "none";
    case StopReason::steady: return "steady";
    case StopReason::fixed_time: return "fixed_time";
    case StopReason::jammed: return "jammed";
    case StopReason::max_time: return "max_time";
    case StopReason::unstable: return "unstable";
    case StopReason::classified: return "classified";
    case StopReason::relaxed: return "relaxed";
  }
  return "unknown";
}

bool shares_preparation(const Scene& scene) {
  return scene.stop->has_production() || scene.stop->relaxes_after_preparation();
}

Simulation::Simulation(const Scene& scene)
    : m_scene(computable(scene)), m_law{1.0, scene.eta}, m_state(random_placement(scene)), m_list(scene.neighbor_skin),
      m_binning(scene.H, profile_bins(scene.H)),
      m_sample_every(std::max<std::int64_t>(1, std::llround(1.0 / scene.dt))) {
  m_current_chunk.resize(m_binning.bins());
  m_list.set_threads(scene.threads);  // the kernel's loops; results do not depend on it
  apply_growth_stage();
}

double Simulation::body_force() const { return m_phase == Phase::prepare ? m_scene.prep_force : m_scene.f; }

void Simulation::start_phase(Phase phase) {
  m_phase = phase;
  m_phase_steps = 0;
  m_plate_sum = PlateTally{};
  m_plate_sum_steps = 0;
  m_max_overlap_since_sample = 0.0;
  if (phase == Phase::prepare || phase == Phase::produce) {
    // The new body force acts from the first step of the phase: forces are re-evaluated with
    // the velocities in hand (as LAMMPS's setup does at the start of a run).
    compute_forces(m_state, m_list, m_law, body_force());
  }
}

void Simulation::set_threads(int threads) {
  m_scene.threads = std::clamp(threads, 1, SceneLimits::threads_max);
  m_list.set_threads(m_scene.threads);
}

bool Simulation::run(const ProgressHook& hook) {
  const auto start = SimulationClock::now();
  if (m_session_first_step < 0) {
    m_session_start = start;
    m_session_first_step = m_particle_steps;
  }
  bool keep_going = true;
  while (keep_going && m_phase != Phase::done) {
    keep_going = m_phase == Phase::relax ? advance_relax(hook) : advance_dynamics(hook);
  }
  m_total_wall_seconds += seconds_since(start);
  return m_phase == Phase::done;
}

void Simulation::fail(const std::string& quantity, double value, double limit) {
  m_instability = Instability{m_steps, quantity, value, limit, phase_name(m_phase)};
  finish(StopReason::unstable);
}

void Simulation::finish(StopReason reason) {
  m_stop_reason = reason;
  m_phase = Phase::done;
}

Progress Simulation::progress() const {
  Progress p;
  p.phase = m_phase;
  p.phase_time = static_cast<double>(m_phase_steps) * m_scene.dt;
  p.production_time = m_phase == Phase::produce ? p.phase_time : 0.0;
  p.max_time = m_scene.max_time;
  p.steps = m_steps;
  p.particle_steps = m_particle_steps;
  if (!m_samples.empty()) {
    // The latest raw sample; after a restore, until the next sample, the latest stored one.
    p.Q = std::isnan(m_latest_flux) ? m_samples.back().flux : m_latest_flux;
    const std::size_t begin = std::min(window_begin(), m_samples.size() - 1);
    double sum = 0.0;
    for (std::size_t s = begin; s < m_samples.size(); ++s) sum += m_samples[s].flux;
    p.Q_estimate = sum / static_cast<double>(m_samples.size() - begin);
  }
  if (m_session_first_step >= 0) {
    const double elapsed = seconds_since(m_session_start);
    p.particle_steps_per_s = elapsed > 0 ? static_cast<double>(m_particle_steps - m_session_first_step) / elapsed : 0.0;
  }
  return p;
}

bool Simulation::prepared() const {
  return m_phase == Phase::prepare && m_phase_steps >= std::llround(m_scene.prep_time / m_scene.dt);
}

bool Simulation::run_until_prepared(const ProgressHook& hook) {
  m_stop_when_prepared = true;
  run(hook);
  m_stop_when_prepared = false;
  return prepared();
}

Simulation Simulation::from_prepared(const Scene& scene, const std::vector<unsigned char>& prepared_checkpoint) {
  if (!shares_preparation(scene)) {
    throw CheckpointError("a static scene without stop.prepare ends with the relaxation of its placement and does "
                          "not start from a prepared state");
  }
  Simulation simulation = restore_checked(scene, prepared_checkpoint, true);
  if (!simulation.prepared())
    throw CheckpointError("the checkpoint is not a prepared state (taken before the switch to f)");
  return simulation;
}

Simulation Simulation::restore(const Scene& scene, const std::vector<unsigned char>& bytes) {
  return restore_checked(scene, bytes, false);
}

}  // namespace jamflow
