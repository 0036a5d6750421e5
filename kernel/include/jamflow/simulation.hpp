// One scene from placement to result: relaxation, preparation flow, production at f.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/fire.hpp"
#include "jamflow/neighbor_list.hpp"
#include "jamflow/observables.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/state.hpp"
#include "jamflow/stop_rules.hpp"

namespace jamflow {

// The protocol of the paper, section Setup: seeded random placement, FIRE relaxation at f = 0,
// flow at prep_force for prep_time (skipped when prep_time = 0), then the switch to f and
// production until the stop rule, the jammed rule or max_time. Under stop.rule "static" there is
// no production: the run ends with the relaxation (after the preparation flow and a second FIRE
// relaxation with stop.prepare), stop_reason "relaxed", status "static".
enum class Phase : std::int32_t { relax = 0, prepare = 1, produce = 2, done = 3 };
const char* phase_name(Phase phase);

// classified: the classify rule settled the side of Q_th (its Q is a side, not a measurement).
// relaxed: a static scene's FIRE relaxation converged or reached its cap (relaxed.converged says which).
enum class StopReason : std::int32_t { none = 0, steady, fixed_time, jammed, max_time, unstable, classified, relaxed };
const char* stop_reason_name(StopReason reason);

// Why a run was declared numerically unstable: what was measured, where and when.
struct Instability {
  std::int64_t step = 0;
  std::string quantity;
  double value = 0.0;
  double limit = 0.0;
  std::string phase;
};

// A snapshot for progress lines and heartbeats.
struct Progress {
  Phase phase = Phase::relax;
  double phase_time = 0.0;       // simulated time in this phase
  double production_time = 0.0;  // simulated time since the switch to f
  double max_time = 0.0;
  std::int64_t steps = 0;           // MD steps, all phases
  std::int64_t particle_steps = 0;  // mobile disks x (FIRE iterations + MD steps)
  double Q = 0.0;                   // latest sample (raw, not the stored series' mean)
  double Q_estimate = 0.0;          // mean over the current averaging window
  // This process's own rate: particle-steps taken since this object's first run() over the
  // wall time since then. Steps restored from a checkpoint or a prepared state (computed by
  // another process, perhaps hours ago) are not counted.
  double particle_steps_per_s = 0.0;
};

// Called after every sample (about once per unit of simulated time; every 100 FIRE
// iterations while relaxing). Return false to pause: run() then returns with the state
// consistent, ready to checkpoint or continue.
using ProgressHook = std::function<bool(const Progress&)>;

// Numerical-safety limits: a run crossing one stops at once and is reported unstable.
struct StabilityLimits {
  static constexpr double max_overlap_fraction = 0.5;    // (d_ij - r_ij) / d_ij
  static constexpr double max_step_displacement = 0.25;  // |v| dt, in d0
  static constexpr double max_plate_escape = 1.0;        // |z| - H/2, in d0
};

// Whether a scene runs through its family's preparation flow, so that it can start from the
// family's prepared state: false only for stop.rule "static" without stop.prepare, whose run
// ends with the relaxation of the placement (a worker runs it from scratch).
bool shares_preparation(const Scene& scene);

class Simulation {
 public:
  // The production series of samples (one per unit of simulated time) is kept in at most this
  // many stored samples: when full, neighbouring pairs are averaged into one and each stored
  // sample then stands for twice as many raw ones (a power of two, sample_span()). Memory and
  // checkpoints stay bounded (512 KiB of series) however long a run is; the averaging window
  // and its 16 blocks keep their boundaries, since the window always starts at a multiple of
  // the span. Runs of fewer samples than this are unaffected.
  static constexpr std::size_t k_max_stored_samples = std::size_t{1} << 14;

  // Throws SceneError when the scene is of another physics version or needs more memory than
  // k_scene_memory_limit (memory_estimate.hpp), before allocating anything.
  explicit Simulation(const Scene& scene);

  // Advances until the run ends or the hook asks to pause. Returns true when done.
  bool run(const ProgressHook& hook = {});
  bool done() const { return m_phase == Phase::done; }

  // The result document (schema/result.schema.json); only meaningful when done().
  nlohmann::json result() const;
  Progress progress() const;
  const State& state() const { return m_state; }
  const Scene& scene() const { return m_scene; }
  // The kernel's threads from the next step on (at least 1). Results do not depend on it
  // (Checkpoint.ThreadCountDoesNotChangeTheResult), so a worker may change it mid-run.
  void set_threads(int threads);
  // Stored samples of the production series (at most k_max_stored_samples), and how many raw
  // samples each stands for.
  std::size_t stored_samples() const { return m_samples.size(); }
  std::int64_t sample_span() const { return m_sample_span; }

  // Checkpoint: the complete state in a versioned, checksummed binary; restoring it gives a
  // bit-identical continuation. `restore` throws CheckpointError on a damaged file or one
  // written for another scene.
  std::vector<unsigned char> checkpoint() const;
  static Simulation restore(const Scene& scene, const std::vector<unsigned char>& bytes);

  // Shared preparation. run_until_prepared() advances through relaxation and the preparation
  // flow and stops just before the switch to f (returns false when paused by the hook or
  // when the run ended, e.g. unstable, before that point). prepared() is true there. The
  // checkpoint taken at that point restores, through from_prepared, into any scene of the
  // same family (same family_hash), and that run is bit-identical to running the scene
  // from scratch.
  bool run_until_prepared(const ProgressHook& hook = {});
  bool prepared() const;
  // Throws CheckpointError for a scene that does not start from a prepared state
  // (shares_preparation false).
  static Simulation from_prepared(const Scene& scene, const std::vector<unsigned char>& prepared_checkpoint);

 private:
  struct Sample {
    double flux, plate_pressure, plate_force_x;
  };
  void start_phase(Phase phase);
  void apply_growth_stage();
  bool advance_relax(const ProgressHook& hook);
  bool advance_dynamics(const ProgressHook& hook);
  void measure_relaxed_packing();
  bool is_static() const { return !m_scene.stop->has_production(); }
  // A static scene ends with the relaxation in progress: without stop.prepare, or the second
  // one (after the preparation flow: the only relaxation with MD steps before it).
  bool relaxation_ends_run() const;
  static Simulation restore_checked(const Scene& scene, const std::vector<unsigned char>& bytes, bool family_only);
  bool m_stop_when_prepared = false;
  // Whether the production step that ends at m_phase_steps + 1 takes a profile sample
  // (Scene::profile_every).
  bool is_profile_sample() const;
  // With profile, the step's StressObserver::virial (the contacts were binned by the observer).
  void take_sample(bool profile, double virial);
  nlohmann::json flux_trace_json() const;
  void store_sample(const Sample& sample);
  void check_stability(double max_overlap_fraction);
  void finish(StopReason reason);
  void fail(const std::string& quantity, double value, double limit);
  std::size_t window_begin() const;
  double window_force_balance(std::size_t begin) const;
  double body_force() const;
  template <class Io> void visit_fields(Io& io);

  Scene m_scene;
  LinearSpringDashpot m_law;
  State m_state;
  VerletList m_list;
  ProfileBinning m_binning;
  std::int64_t m_sample_every = 20;

  Phase m_phase = Phase::relax;
  FireState m_fire;
  std::int32_t m_growth_stage = 0;
  std::int64_t m_relax_iterations = 0;
  std::int64_t m_steps = 0;
  std::int64_t m_phase_steps = 0;
  std::int64_t m_particle_steps = 0;
  std::int64_t m_production_particle_steps = 0;
  std::int64_t m_production_steps = 0;
  double m_relaxed_plate_pressure = 0.0, m_relaxed_virial_pressure = 0.0;

  // Plate forces summed over the steps since the last sample.
  PlateTally m_plate_sum;
  std::int64_t m_plate_sum_steps = 0;
  double m_max_overlap_since_sample = 0.0;

  // Production averages: per-sample scalars, and z-profiles summed in chunks (see window_begin).
  std::vector<Sample> m_samples;  // each the mean of m_sample_span raw samples
  std::int64_t m_sample_span = 1;
  Sample m_pending{0.0, 0.0, 0.0};  // sums of the raw samples not yet stored
  std::int64_t m_pending_count = 0;
  double m_latest_flux = std::nan("");  // the latest raw sample's Q, for progress() (not checkpointed)
  std::vector<ProfileSums> m_chunks;
  ProfileSums m_current_chunk;
  std::int64_t m_chunk_length = 16;

  StopReason m_stop_reason = StopReason::none;
  // The classifier's first settled answer (steady and classify rules, f > 0): the side, and the
  // production time and particle-steps at which it settled. A full run keeps it as a record of
  // what the classify rule would have answered, and when.
  ThresholdSide m_classified_side = ThresholdSide::undecided;
  double m_classified_time = 0.0;
  std::int64_t m_classified_particle_steps = 0;
  Instability m_instability;
  double m_production_wall_seconds = 0.0;
  double m_total_wall_seconds = 0.0;
  // This process's session (not checkpointed): when run() was first called, at which count.
  std::chrono::steady_clock::time_point m_session_start{};
  std::int64_t m_session_first_step = -1;
};

}  // namespace jamflow
