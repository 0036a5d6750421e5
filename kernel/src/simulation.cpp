// The run protocol, sampling, stop decisions, result assembly and checkpoint contents.
#include "jamflow/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "jamflow/checkpoint.hpp"
#include "jamflow/integrator.hpp"
#include "jamflow/memory_estimate.hpp"
#include "jamflow/provenance.hpp"
#include "jamflow/stop_rules.hpp"
#include "jamflow/units.hpp"

namespace jamflow {

namespace {
using Clock = std::chrono::steady_clock;
constexpr std::int64_t k_fire_iterations_per_hook = 100;
constexpr std::size_t k_max_chunks = 64;
// The x-momentum balance |<F_plates,x> + M f|/(M f) a window must close to before the threshold
// classifier may answer on it (stop_rules.hpp).
constexpr double k_classify_force_balance = 0.05;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::size_t profile_bins(double H) { return static_cast<std::size_t>(std::max(4.0, std::round(H))); }

nlohmann::json finite_or_null(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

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
  return scene.stop.rule != StopRuleKind::static_packing || scene.stop.static_after_preparation;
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
  const auto start = Clock::now();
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

// Relaxation grows the disks from 60% of their diameters in five stages, relaxing with FIRE
// after each: starting from full size, a uniform random placement at phi0 ~ 0.85 has overlaps
// so deep that FIRE can push disks through the plates. Intermediate stages only need the
// deep overlaps gone (max |F| < 1e-5); the last one converges to max |F| < 1e-9.
namespace {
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
    const std::int64_t stage_cap = relaxation_ends_run() ? m_scene.stop.max_iterations : k_default_fire_max_iterations;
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
  return is_static() &&
         (!m_scene.stop.static_after_preparation || m_steps > 0 || std::llround(m_scene.prep_time / m_scene.dt) == 0);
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

bool Simulation::advance_dynamics(const ProgressHook& hook) {
  const double dt = m_scene.dt;
  const auto n = static_cast<std::int64_t>(m_state.size());
  const std::int64_t prepare_steps = std::llround(m_scene.prep_time / dt);
  auto wall_mark = Clock::now();
  while (m_phase == Phase::prepare || m_phase == Phase::produce) {
    if (m_phase == Phase::prepare && m_phase_steps >= prepare_steps) {
      if (m_stop_when_prepared) return false;
      if (is_static()) {
        // stop.prepare: the packing the preparation flow leaves, FIRE-relaxed at full size from
        // rest (the last growth stage again, to max |F| < 1e-9).
        std::fill(m_state.vx.begin(), m_state.vx.end(), 0.0);
        std::fill(m_state.vz.begin(), m_state.vz.end(), 0.0);
        m_phase = Phase::relax;
        apply_growth_stage();
        return true;
      }
      start_phase(Phase::produce);
      continue;
    }
    const bool sample_step = (m_phase_steps + 1) % m_sample_every == 0;
    PlateTally tally;
    double virial = 0.0;
    if (sample_step && m_phase == Phase::produce) {
      StressObserver observer{&m_state, &m_binning, &m_current_chunk};
      tally = velocity_verlet_step(m_state, m_list, m_law, body_force(), dt, observer);
      virial = observer.virial;
    } else {
      tally = velocity_verlet_step(m_state, m_list, m_law, body_force(), dt);
    }
    ++m_steps;
    ++m_phase_steps;
    m_particle_steps += n;
    if (m_phase == Phase::produce) {
      m_production_particle_steps += n;
      ++m_production_steps;
    }
    m_plate_sum.top_fx += tally.top_fx;
    m_plate_sum.top_fz += tally.top_fz;
    m_plate_sum.bottom_fx += tally.bottom_fx;
    m_plate_sum.bottom_fz += tally.bottom_fz;
    ++m_plate_sum_steps;
    m_max_overlap_since_sample = std::max(m_max_overlap_since_sample, tally.max_overlap_fraction);
    if (std::isnan(tally.max_overlap_fraction)) m_max_overlap_since_sample = tally.max_overlap_fraction;
    if (!sample_step) continue;

    if (m_phase == Phase::produce) m_production_wall_seconds += seconds_since(wall_mark);
    wall_mark = Clock::now();
    check_stability(m_max_overlap_since_sample);
    if (m_phase == Phase::done) return true;
    if (m_phase == Phase::produce) take_sample(virial);
    m_plate_sum = PlateTally{};
    m_plate_sum_steps = 0;
    m_max_overlap_since_sample = 0.0;
    if (m_phase == Phase::done) return true;
    if (hook && !hook(progress())) return false;
  }
  return true;
}

void Simulation::check_stability(double max_overlap_fraction) {
  if (!(max_overlap_fraction <= StabilityLimits::max_overlap_fraction)) {
    fail("overlap_fraction", max_overlap_fraction, StabilityLimits::max_overlap_fraction);
    return;
  }
  const double displacement = max_speed(m_state) * m_scene.dt;
  if (!(displacement <= StabilityLimits::max_step_displacement)) {
    fail("step_displacement", displacement, StabilityLimits::max_step_displacement);
    return;
  }
  const double half_height = m_state.channel.half_height();
  double worst_escape = -half_height;
  for (std::size_t i = 0; i < m_state.size(); ++i) {
    const double escape = std::abs(m_state.z[i]) - half_height;
    if (!(escape <= worst_escape)) worst_escape = escape;
  }
  if (!(worst_escape < StabilityLimits::max_plate_escape)) {
    fail("plate_escape", worst_escape, StabilityLimits::max_plate_escape);
  }
}

void Simulation::take_sample(double virial) {
  const double L = m_state.channel.L;
  const double steps = static_cast<double>(m_plate_sum_steps);
  PlateTally mean;
  mean.top_fz = m_plate_sum.top_fz / steps;
  mean.bottom_fz = m_plate_sum.bottom_fz / steps;
  const Sample sample{mass_flux(m_state), plate_pressure(mean, L), (m_plate_sum.top_fx + m_plate_sum.bottom_fx) / steps,
                      virial_pressure(virial, L, m_state.channel.H)};
  if (!std::isfinite(sample.flux)) {
    fail("mass_flux", sample.flux, 0.0);
    return;
  }
  store_sample(sample);
  m_latest_flux = sample.flux;
  m_binning.add_particles(m_state, m_current_chunk);
  ++m_current_chunk.samples;

  const double production_time = static_cast<double>(m_phase_steps) * m_scene.dt;
  const double kinetic_per_disk = kinetic_energy(m_state) / static_cast<double>(m_state.size());
  if (production_time >= 10.0 && is_jammed(kinetic_per_disk, sample.flux, m_scene.H)) {
    finish(StopReason::jammed);
    return;
  }
  if (m_current_chunk.samples == m_chunk_length) {
    m_chunks.push_back(m_current_chunk);
    m_current_chunk.resize(m_binning.bins());
    if (m_chunks.size() == k_max_chunks) {  // merge pairs: chunks stay equal in length
      std::vector<ProfileSums> merged;
      for (std::size_t c = 0; c + 1 < m_chunks.size(); c += 2) {
        merged.push_back(m_chunks[c]);
        merged.back().add(m_chunks[c + 1]);
      }
      m_chunks = std::move(merged);
      m_chunk_length *= 2;
    }
    // At f = 0 any flow is a transient that dies out (slowly: a loose packing loses momentum
    // only to the plates), so only the jammed rule or max_time ends such a run.
    if (m_scene.stop.rule != StopRuleKind::fixed && m_scene.f > 0.0) {
      std::vector<double> flux(m_samples.size());
      std::transform(m_samples.begin(), m_samples.end(), flux.begin(), [](const Sample& s) { return s.flux; });
      const std::size_t begin = window_begin();
      const SeriesStatistics window = block_statistics(flux, begin, flux.size());
      if (is_steady(window, m_scene.stop.rel_tol) && window_force_balance(begin) < m_scene.stop.balance_tol) {
        finish(StopReason::steady);
        return;
      }
      // The classifier trusts a window only once the plates carry the body force: a flow still
      // slowing down after the switch from prep_force (Q far above Q_th and falling, e.g. a
      // packing on its way to arrest) fails this, whatever its Q.
      if (m_classified_side == ThresholdSide::undecided && window_force_balance(begin) < k_classify_force_balance) {
        // One stored sample stands for m_sample_span raw ones.
        const double interval = static_cast<double>(m_sample_every * m_sample_span) * m_scene.dt;
        m_classified_side = classify_against_threshold(window, static_cast<double>(begin) * interval,
                                                       static_cast<double>(flux.size()) * interval, m_scene.max_time,
                                                       flux_threshold(m_scene.H), m_scene.stop.rel_tol);
        if (m_classified_side != ThresholdSide::undecided) {
          m_classified_time = production_time;
          m_classified_particle_steps = m_particle_steps;
          // stop_on "below": an "above" verdict is only recorded; the steady rule ends the run.
          const bool ends_run = m_scene.stop.rule == StopRuleKind::classify &&
                                (!m_scene.stop.stop_on_below_only || m_classified_side == ThresholdSide::below);
          if (ends_run) {
            finish(StopReason::classified);
            return;
          }
        }
      }
    }
  }
  if (m_scene.stop.rule == StopRuleKind::fixed && production_time >= m_scene.stop.time - 0.5 * m_scene.dt) {
    finish(StopReason::fixed_time);
  } else if (production_time >= m_scene.max_time - 0.5 * m_scene.dt) {
    finish(StopReason::max_time);
  }
}

void Simulation::store_sample(const Sample& sample) {
  m_pending.flux += sample.flux;
  m_pending.plate_pressure += sample.plate_pressure;
  m_pending.plate_force_x += sample.plate_force_x;
  m_pending.virial_pressure += sample.virial_pressure;
  if (++m_pending_count < m_sample_span) return;
  const double span = static_cast<double>(m_sample_span);
  m_samples.push_back({m_pending.flux / span, m_pending.plate_pressure / span, m_pending.plate_force_x / span,
                       m_pending.virial_pressure / span});
  m_pending = Sample{0.0, 0.0, 0.0, 0.0};
  m_pending_count = 0;
  if (m_samples.size() < k_max_stored_samples) return;
  // Full: average neighbouring pairs in place (equal weights: both hold m_sample_span samples).
  const std::size_t half = m_samples.size() / 2;
  for (std::size_t k = 0; k < half; ++k) {
    const Sample& a = m_samples[2 * k];
    const Sample& b = m_samples[2 * k + 1];
    m_samples[k] = {0.5 * (a.flux + b.flux), 0.5 * (a.plate_pressure + b.plate_pressure),
                    0.5 * (a.plate_force_x + b.plate_force_x), 0.5 * (a.virial_pressure + b.virial_pressure)};
  }
  m_samples.resize(half);
  m_sample_span *= 2;
}

// The averaging window is the second half of production, aligned to profile chunks: with C
// complete chunks of equal length, the last ceil(C/2) of them plus the chunk in progress.
// |<F_plates,x> + M f| / (M f) over the samples from `begin` on; NaN for f = 0 or no samples.
double Simulation::window_force_balance(std::size_t begin) const {
  if (!(m_scene.f > 0.0) || begin >= m_samples.size()) return std::nan("");
  double plate_force_x = 0.0;
  for (std::size_t k = begin; k < m_samples.size(); ++k) plate_force_x += m_samples[k].plate_force_x;
  plate_force_x /= static_cast<double>(m_samples.size() - begin);
  const double body_force_total = m_state.total_mass() * m_scene.f;
  return std::abs(plate_force_x + body_force_total) / body_force_total;
}

// Q(t) over the production phase for a reader's eye (the dashboard): block means of
// consecutive stored samples, at most k_flux_trace_points of them, each at its block's mean
// time. Bounded with the series it is made from (k_max_stored_samples); `block` counts raw
// samples (one per sample interval), so a point stands for block x sample interval of time.
nlohmann::json Simulation::flux_trace_json() const {
  constexpr std::size_t k_flux_trace_points = 200;
  const std::size_t n = m_samples.size();
  const std::size_t block = std::max<std::size_t>(1, (n + k_flux_trace_points - 1) / k_flux_trace_points);
  const double span = static_cast<double>(m_sample_span);
  const double sample_time = static_cast<double>(m_sample_every) * m_scene.dt;
  nlohmann::json t = nlohmann::json::array(), Q = nlohmann::json::array();
  for (std::size_t first = 0; first < n; first += block) {
    const std::size_t last = std::min(n, first + block);
    double sum = 0.0;
    for (std::size_t k = first; k < last; ++k) sum += m_samples[k].flux;
    const double count = static_cast<double>(last - first);
    // Stored sample k holds raw samples k span .. (k + 1) span - 1; raw sample j is at (j + 1) sample_time.
    t.push_back(sample_time * ((static_cast<double>(first + last) * span + 1.0) / 2.0));
    Q.push_back(finite_or_null(sum / count));
  }
  return {{"t", t}, {"Q", Q}, {"block", block * static_cast<std::size_t>(m_sample_span)}};
}

std::size_t Simulation::window_begin() const {
  // In raw samples a multiple of the chunk length, itself a multiple of the span (both powers
  // of two, chunks of at least 16 raw samples and at most 64 chunks against 2^13 stored samples).
  const std::size_t complete = m_chunks.size();
  return (complete / 2) * static_cast<std::size_t>(m_chunk_length) / static_cast<std::size_t>(m_sample_span);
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

nlohmann::json Simulation::result() const {
  using nlohmann::json;
  const double L = m_state.channel.L;
  const double H = m_state.channel.H;
  const auto n = static_cast<std::int64_t>(m_state.size());
  json out;
  json relaxed = {{"plate_pressure", finite_or_null(m_relaxed_plate_pressure)},
                  {"virial_pressure", finite_or_null(m_relaxed_virial_pressure)},
                  {"converged", m_fire.converged},
                  {"max_force", finite_or_null(m_fire.max_force)},
                  {"iterations", m_relax_iterations}};
  const std::size_t begin = m_samples.empty() ? 0 : std::min(window_begin(), m_samples.size() - 1);
  std::vector<double> flux, pressure, virial;
  for (std::size_t s = begin; s < m_samples.size(); ++s) {
    flux.push_back(m_samples[s].flux);
    pressure.push_back(m_samples[s].plate_pressure);
    virial.push_back(m_samples[s].virial_pressure);
  }
  auto mean_of = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return v.empty() ? std::nan("") : sum / static_cast<double>(v.size());
  };
  const SeriesStatistics flux_statistics = block_statistics(flux, 0, flux.size());
  const SeriesStatistics pressure_statistics = block_statistics(pressure, 0, pressure.size());
  const double Q = mean_of(flux);
  const double force_balance = window_force_balance(begin);

  // What the run is (docs/analysis.md, "What a run is"): jammed only when the jammed rule fired;
  // a run that settled (steady, fixed time, classified, or max_time without drift) is flowing
  // or below_threshold by its Q; a max_time stop while Q still drifts is unsettled.
  const double drift = relative_drift(flux_statistics);
  std::string status;
  if (m_stop_reason == StopReason::unstable) {
    status = "unstable";
  } else if (m_stop_reason == StopReason::jammed) {
    status = "jammed";
  } else if (m_stop_reason == StopReason::relaxed) {
    status = "static";
  } else if (m_stop_reason == StopReason::classified) {
    status = m_classified_side == ThresholdSide::above ? "flowing" : "below_threshold";
  } else if (m_stop_reason == StopReason::max_time && m_scene.stop.rule != StopRuleKind::fixed &&
             is_drifting(flux_statistics, m_scene.stop.rel_tol)) {
    status = "unsettled";
  } else {
    status = std::abs(Q) > flux_threshold(H) ? "flowing" : "below_threshold";
  }
  out["status"] = status;
  out["stop_reason"] = stop_reason_name(m_stop_reason);
  out["drift"] = finite_or_null(drift);
  if (m_classified_side == ThresholdSide::undecided) {
    out["classification"] = nullptr;
  } else {
    out["classification"] = {{"side", threshold_side_name(m_classified_side)},
                             {"production_time", m_classified_time},
                             {"particle_steps", m_classified_particle_steps}};
  }
  out["N"] = n;
  out["phi0"] = realised_phi0(m_scene, n);
  out["phi0_requested"] = m_scene.phi0;
  out["Q"] = finite_or_null(Q);
  out["Q_err"] = finite_or_null(flux_statistics.standard_error);
  out["Q_threshold"] = flux_threshold(H);
  out["plate_pressure"] = finite_or_null(mean_of(pressure));
  out["plate_pressure_err"] = finite_or_null(pressure_statistics.standard_error);
  out["virial_pressure"] = finite_or_null(mean_of(virial));
  out["force_balance"] = finite_or_null(force_balance);
  if (m_stop_reason == StopReason::relaxed) {
    // No production: the packing is at rest (FIRE's velocities are zeroed), so Q is 0 and the
    // plate pressure is the relaxed packing's, P = Pi.
    out["Q"] = 0.0;
    out["Q_err"] = 0.0;
    out["plate_pressure"] = finite_or_null(m_relaxed_plate_pressure);
    out["plate_pressure_err"] = 0.0;
    out["virial_pressure"] = finite_or_null(m_relaxed_virial_pressure);
  }
  out["relaxed"] = relaxed;

  // z-profiles over the same window (the profile chunks of the window plus the one in progress).
  ProfileSums window;
  window.resize(m_binning.bins());
  for (std::size_t c = m_chunks.size() / 2; c < m_chunks.size(); ++c) window.add(m_chunks[c]);
  window.add(m_current_chunk);
  const double samples = static_cast<double>(std::max<std::int64_t>(1, window.samples));
  const double bin_area = L * m_binning.width();
  json z, u, phi, sxz, sxz_contact, sxz_kinetic, szz, szz_contact, szz_kinetic;
  for (std::size_t b = 0; b < m_binning.bins(); ++b) {
    z.push_back(m_binning.centre(b));
    u.push_back(window.mass[b] > 0 ? window.momentum_x[b] / window.mass[b] : 0.0);
    phi.push_back(window.area[b] / (samples * bin_area));
    const double contact_xz = -window.contact_xz[b] / (samples * bin_area);
    const double kinetic_xz = -window.kinetic_xz[b] / (samples * bin_area);
    const double contact_zz = window.contact_zz[b] / (samples * bin_area);
    const double kinetic_zz = window.kinetic_zz[b] / (samples * bin_area);
    sxz.push_back(contact_xz + kinetic_xz);
    sxz_contact.push_back(contact_xz);
    sxz_kinetic.push_back(kinetic_xz);
    szz.push_back(contact_zz + kinetic_zz);
    szz_contact.push_back(contact_zz);
    szz_kinetic.push_back(kinetic_zz);
  }
  out["velocity_profile"] = {{"z", z}, {"u", u}};
  out["packing_profile"] = {{"z", z}, {"phi", phi}};
  out["stress_profile"] = {{"z", z},
                           {"sigma_xz", sxz},
                           {"sigma_xz_contact", sxz_contact},
                           {"sigma_xz_kinetic", sxz_kinetic},
                           {"sigma_zz", szz},
                           {"sigma_zz_contact", szz_contact},
                           {"sigma_zz_kinetic", szz_kinetic}};

  const double production_time = static_cast<double>(m_production_steps) * m_scene.dt;
  out["steps"] = m_steps;
  out["sim_time"] = static_cast<double>(m_steps) * m_scene.dt;
  out["production_time"] = production_time;
  // Raw samples not yet stored (fewer than the span) are left out of the window's averages.
  out["window"] = {{"start_time",
                    static_cast<double>(begin * static_cast<std::size_t>(m_sample_span * m_sample_every)) * m_scene.dt},
                   {"end_time", production_time},
                   {"samples", flux.size() * static_cast<std::size_t>(m_sample_span)}};
  out["flux_trace"] = flux_trace_json();
  out["particle_steps"] = m_particle_steps;
  // The steps up to the switch to f: the family's preparation, which jobs of a family share (a
  // worker computes it once and starts every job of the family from it).
  out["preparation_particle_steps"] = m_particle_steps - m_production_particle_steps;
  out["wall_seconds"] = m_total_wall_seconds;
  out["particle_steps_per_s"] = m_production_wall_seconds > 0
                                    ? static_cast<double>(m_production_particle_steps) / m_production_wall_seconds
                                    : 0.0;
  if (m_stop_reason == StopReason::unstable) {
    out["unstable"] = {{"step", m_instability.step},
                       {"phase", m_instability.phase},
                       {"quantity", m_instability.quantity},
                       {"value", finite_or_null(m_instability.value)},
                       {"value_text", std::to_string(m_instability.value)},
                       {"limit", m_instability.limit}};
    out["reason"] = m_instability.quantity + " = " + std::to_string(m_instability.value) + " beyond the limit " +
                    std::to_string(m_instability.limit) + " at step " + std::to_string(m_instability.step) + " (" +
                    m_instability.phase + ")";
  }
  out["scene"] = canonical_json(m_scene);
  out["provenance"] = provenance_json(m_scene);
  return out;
}

// Every field that determines the continuation, in one order for writing and reading.
template <class Io> void Simulation::visit_fields(Io& io) {
  io.field(m_state.x);
  io.field(m_state.z);
  io.field(m_state.vx);
  io.field(m_state.vz);
  io.field(m_state.fx);
  io.field(m_state.fz);
  io.field(m_state.radius);
  io.field(m_state.mass);
  io.field(m_state.inv_mass);
  io.field(m_list.x_reference);
  io.field(m_list.z_reference);
  io.field(m_phase);
  io.field(m_fire.dt);
  io.field(m_fire.alpha);
  io.field(m_fire.positive_steps);
  io.field(m_fire.iterations);
  io.field(m_fire.max_force);
  io.field(m_fire.converged);
  io.field(m_growth_stage);
  io.field(m_relax_iterations);
  io.field(m_steps);
  io.field(m_phase_steps);
  io.field(m_particle_steps);
  io.field(m_production_particle_steps);
  io.field(m_production_steps);
  io.field(m_relaxed_plate_pressure);
  io.field(m_relaxed_virial_pressure);
  io.field(m_plate_sum.top_fx);
  io.field(m_plate_sum.top_fz);
  io.field(m_plate_sum.bottom_fx);
  io.field(m_plate_sum.bottom_fz);
  io.field(m_plate_sum_steps);
  io.field(m_max_overlap_since_sample);
  std::uint64_t sample_count = m_samples.size();
  io.field(sample_count);
  if (sample_count > k_max_stored_samples) throw CheckpointError("checkpoint sample series is longer than the cap");
  m_samples.resize(sample_count);
  for (Sample& s : m_samples) {
    io.field(s.flux);
    io.field(s.plate_pressure);
    io.field(s.plate_force_x);
    io.field(s.virial_pressure);
  }
  io.field(m_sample_span);
  io.field(m_pending.flux);
  io.field(m_pending.plate_pressure);
  io.field(m_pending.plate_force_x);
  io.field(m_pending.virial_pressure);
  io.field(m_pending_count);
  std::uint64_t chunk_count = m_chunks.size();
  io.field(chunk_count);
  m_chunks.resize(chunk_count);
  auto profile = [&io](ProfileSums& sums) {
    io.field(sums.mass);
    io.field(sums.momentum_x);
    io.field(sums.area);
    io.field(sums.kinetic_xz);
    io.field(sums.kinetic_zz);
    io.field(sums.contact_xz);
    io.field(sums.contact_zz);
    io.field(sums.samples);
  };
  for (ProfileSums& chunk : m_chunks) profile(chunk);
  profile(m_current_chunk);
  io.field(m_chunk_length);
  io.field(m_stop_reason);
  io.field(m_instability.step);
  io.field(m_instability.quantity);
  io.field(m_instability.value);
  io.field(m_instability.limit);
  io.field(m_instability.phase);
  io.field(m_production_wall_seconds);
  io.field(m_total_wall_seconds);
  io.field(m_classified_side);
  io.field(m_classified_time);
  io.field(m_classified_particle_steps);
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

std::vector<unsigned char> Simulation::checkpoint() const {
  CheckpointWriter writer;
  std::string scene_text = canonical_text(m_scene);
  std::string family = family_text(m_scene);
  writer.field(family);
  writer.field(scene_text);
  const_cast<Simulation*>(this)->visit_fields(writer);  // the writer only reads the fields
  return writer.finish();
}

Simulation Simulation::restore_checked(const Scene& scene, const std::vector<unsigned char>& bytes, bool family_only) {
  CheckpointReader reader(bytes);
  std::string family, scene_text;
  reader.field(family);
  reader.field(scene_text);
  if (family != family_text(scene)) {
    throw CheckpointError("the checkpoint was written for another scene family: " + family);
  }
  if (!family_only && scene_text != canonical_text(scene)) {
    throw CheckpointError("the checkpoint was written for another scene: " + scene_text);
  }
  Simulation simulation(scene);
  simulation.visit_fields(reader);
  if (!reader.at_end()) throw CheckpointError("checkpoint has trailing data after its fields");
  const std::size_t n = simulation.m_state.size();
  for (const auto* column :
       {&simulation.m_state.z, &simulation.m_state.vx, &simulation.m_state.vz, &simulation.m_state.fx,
        &simulation.m_state.fz, &simulation.m_state.radius, &simulation.m_state.mass, &simulation.m_state.inv_mass,
        &simulation.m_list.x_reference, &simulation.m_list.z_reference}) {
    if (column->size() != n) throw CheckpointError("checkpoint columns disagree in length");
  }
  if (n != static_cast<std::size_t>(particle_count(scene)) ||
      simulation.m_current_chunk.bins() != simulation.m_binning.bins()) {
    throw CheckpointError("checkpoint does not match the scene's disk count or profile bins");
  }
  for (const auto& chunk : simulation.m_chunks) {
    if (chunk.bins() != simulation.m_binning.bins())
      throw CheckpointError("checkpoint profile chunk has the wrong size");
  }
  const std::int64_t span = simulation.m_sample_span;
  if (simulation.m_samples.size() >= k_max_stored_samples || span < 1 || (span & (span - 1)) != 0 ||
      simulation.m_pending_count < 0 || simulation.m_pending_count >= span) {
    throw CheckpointError("checkpoint sample series is out of range");
  }
  if (static_cast<std::int32_t>(simulation.m_phase) < 0 || static_cast<std::int32_t>(simulation.m_phase) > 3) {
    throw CheckpointError("checkpoint phase is out of range");
  }
  simulation.m_list.build_from_reference(simulation.m_state);
  return simulation;
}

}  // namespace jamflow
