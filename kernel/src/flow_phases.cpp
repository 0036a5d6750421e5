// The flow phases: the preparation flow at prep_force, the switch to f, and production with its
// samples, stability checks, averaging window and stop decisions.
#include <algorithm>
#include <cmath>

#include "jamflow/integrator.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/stop_rules.hpp"
#include "simulation_clock.hpp"

namespace jamflow {

namespace {
constexpr std::size_t k_max_chunks = 64;
// The x-momentum balance |<F_plates,x> + M f|/(M f) a window must close to before the threshold
// classifier may answer on it (stop_rules.hpp).
constexpr double k_classify_force_balance = 0.05;
}  // namespace

bool Simulation::advance_dynamics(const ProgressHook& hook) {
  const double dt = m_scene.dt;
  const auto n = static_cast<std::int64_t>(m_state.size());
  const std::int64_t prepare_steps = std::llround(m_scene.prep_time / dt);
  auto wall_mark = SimulationClock::now();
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
    const bool profile_step = sample_step && m_phase == Phase::produce && is_profile_sample();
    PlateTally tally;
    double virial = 0.0;
    if (profile_step) {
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
    wall_mark = SimulationClock::now();
    check_stability(m_max_overlap_since_sample);
    if (m_phase == Phase::done) return true;
    if (m_phase == Phase::produce) take_sample(profile_step, virial);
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
  // The largest |z| and whether any z is NaN, each exact in any order (the loop vectorises).
  const double half_height = m_state.channel.half_height();
  const double* z = m_state.z.data();
  double largest_abs_z = 0.0;
  int not_a_number = 0;
#pragma omp simd reduction(max : largest_abs_z) reduction(| : not_a_number)
  for (std::size_t i = 0; i < m_state.size(); ++i) {
    const double abs_z = std::abs(z[i]);
    largest_abs_z = abs_z > largest_abs_z ? abs_z : largest_abs_z;
    not_a_number |= static_cast<int>(abs_z != abs_z);
  }
  const double worst_escape = not_a_number != 0 ? std::nan("") : largest_abs_z - half_height;
  if (!(worst_escape < StabilityLimits::max_plate_escape)) {
    fail("plate_escape", worst_escape, StabilityLimits::max_plate_escape);
  }
}

bool Simulation::is_profile_sample() const {
  const std::int64_t sample_number = (m_phase_steps + 1) / m_sample_every;  // 1 for the first
  return (sample_number - 1) % m_scene.profile_every == 0;
}

void Simulation::take_sample(bool profile, double virial) {
  const double L = m_state.channel.L;
  const double steps = static_cast<double>(m_plate_sum_steps);
  PlateTally mean;
  mean.top_fz = m_plate_sum.top_fz / steps;
  mean.bottom_fz = m_plate_sum.bottom_fz / steps;
  const Sample sample{mass_flux(m_state), plate_pressure(mean, L),
                      (m_plate_sum.top_fx + m_plate_sum.bottom_fx) / steps};
  if (!std::isfinite(sample.flux)) {
    fail("mass_flux", sample.flux, 0.0);
    return;
  }
  store_sample(sample);
  m_latest_flux = sample.flux;
  if (profile) {
    m_binning.add_particles(m_state, m_current_chunk);
    m_current_chunk.virial += virial;
    ++m_current_chunk.profile_samples;
  }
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
    const WindowTolerances* tolerances = m_scene.stop->window_tolerances();
    if (tolerances != nullptr && m_scene.f > 0.0) {
      std::vector<double> flux(m_samples.size());
      std::transform(m_samples.begin(), m_samples.end(), flux.begin(), [](const Sample& s) { return s.flux; });
      const std::size_t begin = window_begin();
      const SeriesStatistics window = block_statistics(flux, begin, flux.size());
      if (is_steady(window, tolerances->rel_tol) && window_force_balance(begin) < tolerances->balance_tol) {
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
                                                       flux_threshold(m_scene.H), tolerances->rel_tol);
        if (m_classified_side != ThresholdSide::undecided) {
          m_classified_time = production_time;
          m_classified_particle_steps = m_particle_steps;
          // stop_on "below": an "above" verdict is only recorded; the steady rule ends the run.
          if (m_scene.stop->stops_on_side(m_classified_side)) {
            finish(StopReason::classified);
            return;
          }
        }
      }
    }
  }
  if (production_time >= m_scene.stop->production_time_limit() - 0.5 * m_scene.dt) {
    finish(StopReason::fixed_time);
  } else if (production_time >= m_scene.max_time - 0.5 * m_scene.dt) {
    finish(StopReason::max_time);
  }
}

void Simulation::store_sample(const Sample& sample) {
  m_pending.flux += sample.flux;
  m_pending.plate_pressure += sample.plate_pressure;
  m_pending.plate_force_x += sample.plate_force_x;
  if (++m_pending_count < m_sample_span) return;
  const double span = static_cast<double>(m_sample_span);
  m_samples.push_back({m_pending.flux / span, m_pending.plate_pressure / span, m_pending.plate_force_x / span});
  m_pending = Sample{0.0, 0.0, 0.0};
  m_pending_count = 0;
  if (m_samples.size() < k_max_stored_samples) return;
  // Full: average neighbouring pairs in place (equal weights: both hold m_sample_span samples).
  const std::size_t half = m_samples.size() / 2;
  for (std::size_t k = 0; k < half; ++k) {
    const Sample& a = m_samples[2 * k];
    const Sample& b = m_samples[2 * k + 1];
    m_samples[k] = {0.5 * (a.flux + b.flux), 0.5 * (a.plate_pressure + b.plate_pressure),
                    0.5 * (a.plate_force_x + b.plate_force_x)};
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

std::size_t Simulation::window_begin() const {
  // In raw samples a multiple of the chunk length, itself a multiple of the span (both powers
  // of two, chunks of at least 16 raw samples and at most 64 chunks against 2^13 stored samples).
  const std::size_t complete = m_chunks.size();
  return (complete / 2) * static_cast<std::size_t>(m_chunk_length) / static_cast<std::size_t>(m_sample_span);
}

}  // namespace jamflow
