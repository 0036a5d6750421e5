// The result document of a finished run (schema/result.schema.json): status, averages over the
// window, z-profiles, the flux trace, counts and provenance.
#include <algorithm>
#include <cmath>

#include "jamflow/provenance.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/stop_rules.hpp"

namespace jamflow {

namespace {
nlohmann::json finite_or_null(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

}  // namespace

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
  std::vector<double> flux, pressure;
  for (std::size_t s = begin; s < m_samples.size(); ++s) {
    flux.push_back(m_samples[s].flux);
    pressure.push_back(m_samples[s].plate_pressure);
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
  // z-profiles and the virial over the same window: its profile chunks plus the one in progress.
  ProfileSums window;
  window.resize(m_binning.bins());
  for (std::size_t c = m_chunks.size() / 2; c < m_chunks.size(); ++c) window.add(m_chunks[c]);
  window.add(m_current_chunk);
  const double virial_mean =
      window.profile_samples > 0 ? window.virial / static_cast<double>(window.profile_samples) : std::nan("");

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
  } else if (const WindowTolerances* tolerances = m_scene.stop->window_tolerances();
             m_stop_reason == StopReason::max_time && tolerances != nullptr &&
             is_drifting(flux_statistics, tolerances->rel_tol)) {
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
  out["virial_pressure"] = finite_or_null(virial_pressure(virial_mean, L, H));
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

  const double samples = static_cast<double>(std::max<std::int64_t>(1, window.profile_samples));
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
                   {"samples", flux.size() * static_cast<std::size_t>(m_sample_span)},
                   {"profile_samples", window.profile_samples}};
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

}  // namespace jamflow
