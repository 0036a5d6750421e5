// The scene: every input that defines one simulation, validated once where it enters.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "jamflow/physics_version.hpp"
#include "jamflow/stop_rule.hpp"

namespace jamflow {

// A scene field that is missing, of the wrong type, or out of range. `field()` names it
// (dotted for nested keys, e.g. "stop.rel_tol"); `what()` says what is allowed.
class SceneError : public std::invalid_argument {
 public:
  SceneError(std::string field, const std::string& message)
      : std::invalid_argument(message), m_field(std::move(field)) {}
  const std::string& field() const { return m_field; }

 private:
  std::string m_field;
};

// The stop rules (steady, fixed, classify, static) are objects of stop_rule.hpp, one file each
// (stop_rule_<name>.cpp), found by name in stop_rule_table.cpp.

// Limits the validator enforces, exposed so error messages, schema and docs agree.
struct SceneLimits {
  static constexpr double phi0_max = 0.95;
  static constexpr double H_min = 5.0;
  static constexpr double H_max = 5000.0;
  static constexpr int L_min = 3;  // two large disks (2 x 1.4) must fit in the period
  static constexpr int L_max = 100000;
  static constexpr double size_ratio_min = 1.0;
  static constexpr double size_ratio_max = 3.0;
  static constexpr double eta_max = 100.0;
  static constexpr double f_max = 10.0;
  // Velocity Verlet on the stiffest pair (two small disks, m_eff = 1/2, omega0 = sqrt(2)) is
  // stable for dt < 2/omega0 = 1.41; dense packings have faster collective modes and blow up
  // (reported unstable) from dt = 0.55-0.6 on (measured, docs/accuracy.md). Before that the
  // physics is wrong: at dt = 0.2 the two-disk restitution is 62% low and Q 3.5% low, at 0.4
  // the restitution is 0. 0.2 is the bound, a factor 2.75 below the blow-up.
  static constexpr double dt_max = 0.2;
  // The dashpot, stepped explicitly, amplifies the relative velocity of a pair unless
  // dt eta / m_eff < 2, i.e. dt eta < 1 for two small disks (m_eff = 1/2); measured: eta = 20
  // at dt = 0.05 blows up. Half of that is allowed.
  static constexpr double dt_eta_max = 0.5;
  static constexpr double time_max = 1e9;
  static constexpr std::int64_t fire_iterations_min = 100;  // stop.max_iterations (static)
  static constexpr std::int64_t fire_iterations_max = 1'000'000'000;
  static constexpr int threads_max = 256;
  static constexpr std::int64_t max_particles = 20'000'000;
};

// Named accuracy presets: the field "accuracy" only changes the defaults of the fields below
// (a field given explicitly wins), so a scene's identity is its resolved fields and a preset
// never appears in the canonical form. Measured cost and error: docs/accuracy.md.
//   "paper" (default): dt = 0.05, the paper's step.
//   "fast": dt = 0.1, half the steps; Q and plate pressure agree with the reference within
//           the run-to-run scatter, the two-disk restitution is 30% low (17% at "paper").
struct AccuracyPreset {
  const char* name;
  double dt;
};
inline constexpr AccuracyPreset k_accuracy_presets[] = {{"paper", 0.05}, {"fast", 0.1}};

inline constexpr int k_default_profile_every = 4;
// Powers of two up to the shortest profile chunk (16 samples), so every chunk holds the same
// number of profile samples.
inline constexpr int k_profile_cadences[] = {1, 2, 4, 8, 16};

struct Scene {
  double phi0 = 0.0;
  double H = 0.0;
  double f = 0.0;
  int L = 200;
  double size_ratio = 1.4;
  double eta = 1.0;
  double dt = 0.05;
  std::uint64_t seed = 1;
  double prep_force = 0.0;                                     // default 0.05 / H, filled in by parse_scene
  double prep_time = 0.0;                                      // default 10 H, filled in by parse_scene
  std::shared_ptr<const StopRule> stop = default_stop_rule();  // never null
  double max_time = 1e5;                                       // cap on the production time (after the switch to f)
  // The z-profiles (velocity, packing, Irving-Kirkwood stress) and the virial pressure are
  // sampled on every profile_every-th sample of production (the 1st, then every profile_every
  // samples), Q and the plate forces on every one (one per unit of time). The stop rules read
  // only the latter, so the trajectory and every other number do not depend on it. What it
  // costs (docs/records/profile-cadence-2026-12-25): near f_c nothing in u and phi and at most
  // 9 % more error in the stress profiles at 4; in a fast flow (f = 25 f_c) the contact
  // stresses' samples are independent and their error grows as sqrt(profile_every). One of
  // k_profile_cadences; in the canonical form only when not k_default_profile_every.
  int profile_every = k_default_profile_every;
  int threads = 1;  // does not change results, so not part of the scene's identity
  // Verlet-list skin, in d0. Not a scene field: parse_scene always leaves 0.3, and it is not
  // part of the identity. Any skin > 0 lists every touching pair (the list is rebuilt before
  // displacements relative to a row's common motion could reach skin/2), so it changes only
  // the cost and the round-off; bench/accuracy
  // sets it on the struct to measure that cost.
  double neighbor_skin = 0.3;
  // The physics this scene is computed with: part of the identity. parse_scene leaves
  // k_physics_version (a scene text may name it, and only this build's version is accepted);
  // code that reads an older build's canonical texts sets it to say which physics made them.
  int physics_version = k_physics_version;
};

// Parses and validates a scene document; fills defaults. Throws SceneError naming the field.
Scene parse_scene(const nlohmann::json& doc);
// Parses text first; malformed JSON is a SceneError with field "".
Scene parse_scene_text(const std::string& text);

// The canonical form: every field present, keys sorted, numbers in one form (shortest
// round-trip; -0 is written 0), physics_version included. `threads` is left out: it never
// changes a result.
//
// Extending the identity: a new input that changes results (e.g. a continuation start,
// "start": {"job_hash": ...}, the final state of another job) joins canonical_json as an
// optional key written only when it is set, and parse_scene accepts it. Scenes without it
// keep their canonical text and hash, so nothing already stored is orphaned; the store
// compares the full canonical text on every hash match, so the new key is part of the
// identity at once. Put it in family_text too when it changes the shared preparation
// (a continuation does: its "preparation" is the other job's state). Changing what an existing
// field means is a physics_version bump instead.
nlohmann::json canonical_json(const Scene& scene);
std::string canonical_text(const Scene& scene);
// Identity of a scene: 128-bit hash of canonical_text, as 32 hex digits.
std::string scene_hash(const Scene& scene);

// A family is the scenes that differ only in f, the stop rule and max_time: they share
// placement, relaxation and preparation flow. family_text is the canonical text without
// those fields; family_hash its identity.
std::string family_text(const Scene& scene);
std::string family_hash(const Scene& scene);

// N from phi0 = pi N (1 + s^2) / (8 L H) (paper, section Setup), rounded to an even number.
std::int64_t particle_count(const Scene& scene);
// The packing fraction that N actually realises.
double realised_phi0(const Scene& scene, std::int64_t n);

}  // namespace jamflow
