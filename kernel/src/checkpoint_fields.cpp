// What a checkpoint of a Simulation holds: every field that determines the continuation, in one
// order for writing and reading, and the checks a restored one passes.
#include "jamflow/checkpoint.hpp"
#include "jamflow/simulation.hpp"

namespace jamflow {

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
  }
  io.field(m_sample_span);
  io.field(m_pending.flux);
  io.field(m_pending.plate_pressure);
  io.field(m_pending.plate_force_x);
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
    io.field(sums.virial);
    io.field(sums.samples);
    io.field(sums.profile_samples);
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
