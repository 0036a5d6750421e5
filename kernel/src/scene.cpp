// Scene validation, defaults, canonical form and identity.
#include "jamflow/scene.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <set>
#include <sstream>
#include <string>

#include "jamflow/hash.hpp"
#include "jamflow/memory_estimate.hpp"
#include "scene_fields.hpp"

namespace jamflow {

namespace {

using nlohmann::json;
using scene_fields::ascii_only;
using scene_fields::canonical_number;
using scene_fields::format_number;
using scene_fields::read_in_range;
using scene_fields::read_integer;
using scene_fields::read_number;
using scene_fields::refuse;
using scene_fields::refuse_unknown_keys;

}  // namespace

Scene parse_scene(const json& doc) {
  if (!doc.is_object()) refuse("", "a scene must be a JSON object");
  refuse_unknown_keys(doc,
                      {"phi0", "H", "f", "L", "size_ratio", "eta", "dt", "seed", "prep_force", "prep_time", "stop",
                       "max_time", "threads", "accuracy", "physics_version", "profile_every"},
                      "");
  for (const char* required : {"phi0", "H", "f"}) {
    if (!doc.contains(required)) refuse(required, std::string(required) + " is required");
  }
  Scene scene;
  if (doc.contains("physics_version")) {
    const json& value = doc.at("physics_version");
    if (!value.is_number_integer() || value.get<std::int64_t>() != k_physics_version) {
      refuse("physics_version", "physics_version must be " + std::to_string(k_physics_version) +
                                    ", the physics this build computes, got " +
                                    ascii_only(value.dump(-1, ' ', true, json::error_handler_t::replace)) +
                                    " (a scene of another physics version is computed by a build that has it)");
    }
  }
  if (doc.contains("accuracy")) {
    const json& value = doc.at("accuracy");
    const AccuracyPreset* preset = nullptr;
    if (value.is_string()) {
      for (const AccuracyPreset& candidate : k_accuracy_presets) {
        if (value.get<std::string>() == candidate.name) preset = &candidate;
      }
    }
    if (preset == nullptr) {
      refuse("accuracy", "accuracy must be \"paper\" or \"fast\", got " +
                             ascii_only(value.dump(-1, ' ', true, json::error_handler_t::replace)));
    }
    scene.dt = preset->dt;
  }
  scene.phi0 = read_in_range(doc, "phi0", "phi0", 0.0, SceneLimits::phi0_max, true);
  scene.H = read_in_range(doc, "H", "H", SceneLimits::H_min, SceneLimits::H_max, false);
  scene.f = read_in_range(doc, "f", "f", 0.0, SceneLimits::f_max, false);
  if (doc.contains("L"))
    scene.L = static_cast<int>(read_integer(doc, "L", "L", SceneLimits::L_min, SceneLimits::L_max));
  if (doc.contains("size_ratio")) {
    scene.size_ratio =
        read_in_range(doc, "size_ratio", "size_ratio", SceneLimits::size_ratio_min, SceneLimits::size_ratio_max, false);
  }
  if (2.0 * scene.size_ratio > scene.L) {
    refuse("L", "L must be at least two large diameters (2 x size_ratio = " + format_number(2.0 * scene.size_ratio) +
                    "), got " + std::to_string(scene.L));
  }
  if (doc.contains("eta")) scene.eta = read_in_range(doc, "eta", "eta", 0.0, SceneLimits::eta_max, false);
  if (doc.contains("dt")) {
    const double dt = read_number(doc, "dt", "dt");
    if (!(dt > 0.0 && dt <= SceneLimits::dt_max)) {
      refuse("dt", "dt must be in (0, " + format_number(SceneLimits::dt_max) + "], got " + format_number(dt) +
                       ": beyond it the restitution and the flow near f_c are wrong, and dense packings blow up "
                       "from dt = 0.55 (docs/accuracy.md)");
    }
    scene.dt = dt;
  }
  if (!(scene.dt * scene.eta <= SceneLimits::dt_eta_max)) {
    refuse("dt", "dt must be at most " + format_number(SceneLimits::dt_eta_max) +
                     " / eta = " + format_number(SceneLimits::dt_eta_max / scene.eta) +
                     " for eta = " + format_number(scene.eta) + ", got " + format_number(scene.dt) +
                     ": the explicit dashpot step amplifies pair velocities when dt eta >= 1 (docs/accuracy.md)");
  }
  if (doc.contains("seed")) {
    scene.seed = static_cast<std::uint64_t>(read_integer(doc, "seed", "seed", 0, (std::int64_t{1} << 53)));
  }
  scene.prep_force = 0.05 / scene.H;
  if (doc.contains("prep_force"))
    scene.prep_force = read_in_range(doc, "prep_force", "prep_force", 0.0, SceneLimits::f_max, false);
  scene.prep_time = 10.0 * scene.H;
  if (doc.contains("prep_time"))
    scene.prep_time = read_in_range(doc, "prep_time", "prep_time", 0.0, SceneLimits::time_max, false);
  if (doc.contains("stop")) scene.stop = parse_stop_rule(doc.at("stop"));
  if (!scene.stop->has_production() && scene.f != 0.0) {
    refuse("stop.rule", std::string("stop.rule \"") + scene.stop->name() +
                            "\" relaxes a packing at rest and needs f = 0, got f = " + format_number(scene.f) +
                            " (a forced run needs a rule with production: \"steady\", \"fixed\" or \"classify\")");
  }
  if (doc.contains("max_time"))
    scene.max_time = read_in_range(doc, "max_time", "max_time", 0.0, SceneLimits::time_max, true);
  if (doc.contains("threads"))
    scene.threads = static_cast<int>(read_integer(doc, "threads", "threads", 1, SceneLimits::threads_max));
  if (doc.contains("profile_every")) {
    const std::int64_t every = read_integer(doc, "profile_every", "profile_every", 1, 16);
    if ((every & (every - 1)) != 0) {
      refuse("profile_every", "profile_every must be 1, 2, 4, 8 or 16 (samples between two profile samples), got " +
                                  std::to_string(every));
    }
    scene.profile_every = static_cast<int>(every);
  }

  const std::int64_t n = particle_count(scene);
  if (n < 2) {
    refuse("phi0", "phi0 = " + format_number(scene.phi0) + " gives fewer than 2 disks in L x H = " +
                       std::to_string(scene.L) + " x " + format_number(scene.H) + "; raise phi0, L or H");
  }
  if (n > SceneLimits::max_particles) {
    refuse("L", "the scene has " + std::to_string(n) + " disks, more than the limit of " +
                    std::to_string(SceneLimits::max_particles) + "; lower L or H");
  }
  check_memory(scene);
  return scene;
}

Scene parse_scene_text(const std::string& text) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& error) {
    // Not only parse_error: a number too large for a double ("1e400") is an out_of_range.
    // The parser quotes the bytes it last read, which may be invalid UTF-8; the message is
    // made ASCII so that it can itself be sent as JSON.
    throw SceneError("", "the scene is not valid JSON: " + ascii_only(error.what()));
  }
  return parse_scene(doc);
}

json canonical_json(const Scene& scene) {
  // nlohmann::json's default object is a std::map: keys come out sorted; doubles are written
  // in the shortest form that reads back to the same value.
  const json stop = scene.stop->canonical_json();
  json out{{"phi0", canonical_number(scene.phi0)},
           {"H", canonical_number(scene.H)},
           {"f", canonical_number(scene.f)},
           {"L", scene.L},
           {"size_ratio", canonical_number(scene.size_ratio)},
           {"eta", canonical_number(scene.eta)},
           {"dt", canonical_number(scene.dt)},
           {"seed", scene.seed},
           {"prep_force", canonical_number(scene.prep_force)},
           {"prep_time", canonical_number(scene.prep_time)},
           {"stop", stop},
           {"max_time", canonical_number(scene.max_time)},
           {"physics_version", scene.physics_version}};
  if (scene.profile_every != k_default_profile_every) out["profile_every"] = scene.profile_every;
  return out;
}

std::string canonical_text(const Scene& scene) { return canonical_json(scene).dump(); }

std::string scene_hash(const Scene& scene) { return hash128_hex(canonical_text(scene)); }

std::string family_text(const Scene& scene) {
  nlohmann::json family = canonical_json(scene);
  family.erase("f");
  family.erase("stop");
  family.erase("max_time");
  family.erase("profile_every");  // production only: the preparation takes no profiles
  return family.dump();
}

std::string family_hash(const Scene& scene) { return hash128_hex(family_text(scene)); }

std::int64_t particle_count(const Scene& scene) {
  const double s = scene.size_ratio;
  const double exact = 8.0 * scene.L * scene.H * scene.phi0 / (std::numbers::pi * (1.0 + s * s));
  if (!(exact < 4.0e18)) return std::numeric_limits<std::int64_t>::max();
  return 2 * static_cast<std::int64_t>(std::llround(exact / 2.0));
}

double realised_phi0(const Scene& scene, std::int64_t n) {
  const double s = scene.size_ratio;
  return std::numbers::pi * static_cast<double>(n) * (1.0 + s * s) / (8.0 * scene.L * scene.H);
}

}  // namespace jamflow
