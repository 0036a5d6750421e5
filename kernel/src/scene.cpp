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

namespace jamflow {

namespace {

using nlohmann::json;

// The shortest decimal that reads back to the same double.
std::string format_number(double value) {
  for (int precision = 1; precision < 17; ++precision) {
    std::ostringstream out;
    out.precision(precision);
    out << value;
    // strtod, not std::stod: stod throws on a subnormal such as 4.9e-324 (ERANGE).
    if (std::strtod(out.str().c_str(), nullptr) == value) return out.str();
  }
  std::ostringstream out;
  out.precision(17);
  out << value;
  return out.str();
}

// Bytes outside ASCII written as \xNN, so the text is valid UTF-8 whatever it quotes.
std::string ascii_only(const std::string& text) {
  static constexpr char k_hex[] = "0123456789abcdef";
  std::string out;
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      out += c;
    } else {
      out += "\\x";
      out += k_hex[byte >> 4];
      out += k_hex[byte & 0xf];
    }
  }
  return out;
}

// -0 read as 0: the one double value with two spellings (f = -0.0 is the scene f = 0).
double canonical_number(double x) { return x == 0.0 ? 0.0 : x; }

[[noreturn]] void refuse(const std::string& field, const std::string& message) { throw SceneError(field, message); }

double read_number(const json& doc, const std::string& key, const std::string& field) {
  const json& value = doc.at(key);
  if (!value.is_number()) refuse(field, field + " must be a number, got " + std::string(value.type_name()));
  const double x = value.get<double>();
  if (!std::isfinite(x)) refuse(field, field + " must be finite");
  return canonical_number(x);
}

// Reads a number that must lie in [lo, hi] (or (lo, hi] when lo_open).
double read_in_range(const json& doc, const std::string& key, const std::string& field, double lo, double hi,
                     bool lo_open) {
  const double x = read_number(doc, key, field);
  const bool below = lo_open ? !(x > lo) : !(x >= lo);
  if (below || !(x <= hi)) {
    refuse(field, field + " must be in " + (lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
                      "], got " + format_number(x));
  }
  return x;
}

std::int64_t read_integer(const json& doc, const std::string& key, const std::string& field, std::int64_t lo,
                          std::int64_t hi) {
  const json& value = doc.at(key);
  if (!value.is_number()) refuse(field, field + " must be an integer, got " + std::string(value.type_name()));
  if (value.is_number_float()) {
    const double x = value.get<double>();
    if (!std::isfinite(x) || x != std::floor(x) || std::abs(x) > 9.0e15) {
      refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                        format_number(x));
    }
  }
  if (value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) {
    refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  const auto n = value.is_number_float() ? static_cast<std::int64_t>(value.get<double>()) : value.get<std::int64_t>();
  if (n < lo || n > hi) {
    refuse(field, field + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                      std::to_string(n));
  }
  return n;
}

void refuse_unknown_keys(const json& doc, const std::set<std::string>& allowed, const std::string& prefix) {
  for (const auto& item : doc.items()) {
    if (!allowed.contains(item.key())) {
      std::string list;
      for (const auto& key : allowed) list += (list.empty() ? "" : ", ") + key;
      refuse(prefix + item.key(), "unknown field '" + prefix + item.key() + "' (allowed: " + list + ")");
    }
  }
}

StopRule parse_stop(const json& doc) {
  if (!doc.is_object()) refuse("stop", "stop must be an object like {\"rule\": \"steady\", \"rel_tol\": 0.02}");
  if (!doc.contains("rule")) {
    refuse("stop.rule", "stop.rule is required: \"steady\", \"fixed\", \"classify\" or \"static\"");
  }
  const json& rule = doc.at("rule");
  if (!rule.is_string()) refuse("stop.rule", "stop.rule must be \"steady\", \"fixed\", \"classify\" or \"static\"");
  StopRule stop;
  if (rule.get<std::string>() == "steady" || rule.get<std::string>() == "classify") {
    stop.rule = rule.get<std::string>() == "steady" ? StopRuleKind::steady : StopRuleKind::classify;
    std::set<std::string> allowed = {"rule", "rel_tol", "balance_tol"};
    if (stop.rule == StopRuleKind::classify) allowed.insert("stop_on");
    refuse_unknown_keys(doc, allowed, "stop.");
    if (doc.contains("rel_tol")) stop.rel_tol = read_in_range(doc, "rel_tol", "stop.rel_tol", 1e-4, 0.5, false);
    if (doc.contains("balance_tol")) {
      stop.balance_tol = read_in_range(doc, "balance_tol", "stop.balance_tol", 1e-4, 0.5, false);
    }
    if (doc.contains("stop_on")) {
      const json& sides = doc.at("stop_on");
      if (!sides.is_string() || (sides != "either" && sides != "below")) {
        refuse("stop.stop_on", "stop.stop_on must be \"either\" (the default: a settled \"above\" or \"below\" ends "
                               "the run) or \"below\" (only a settled \"below\" does)");
      }
      stop.stop_on_below_only = sides == "below";
    }
  } else if (rule.get<std::string>() == "fixed") {
    refuse_unknown_keys(doc, {"rule", "time"}, "stop.");
    stop.rule = StopRuleKind::fixed;
    if (!doc.contains("time")) refuse("stop.time", "stop.time is required for the fixed rule, in (0, 1e9]");
    stop.time = read_in_range(doc, "time", "stop.time", 0.0, SceneLimits::time_max, true);
  } else if (rule.get<std::string>() == "static") {
    refuse_unknown_keys(doc, {"rule", "prepare", "max_iterations"}, "stop.");
    stop.rule = StopRuleKind::static_packing;
    if (doc.contains("max_iterations")) {
      stop.max_iterations = read_integer(doc, "max_iterations", "stop.max_iterations", SceneLimits::fire_iterations_min,
                                         SceneLimits::fire_iterations_max);
    }
    if (doc.contains("prepare")) {
      if (!doc.at("prepare").is_boolean()) {
        refuse("stop.prepare", "stop.prepare must be true (run the preparation flow before the final FIRE "
                               "relaxation) or false (the default: relax the placement only)");
      }
      stop.static_after_preparation = doc.at("prepare").get<bool>();
    }
  } else {
    refuse("stop.rule", "stop.rule must be \"steady\", \"fixed\", \"classify\" or \"static\", got \"" +
                            ascii_only(rule.get<std::string>()) + "\"");
  }
  return stop;
}

}  // namespace

Scene parse_scene(const json& doc) {
  if (!doc.is_object()) refuse("", "a scene must be a JSON object");
  refuse_unknown_keys(doc,
                      {"phi0", "H", "f", "L", "size_ratio", "eta", "dt", "seed", "prep_force", "prep_time", "stop",
                       "max_time", "threads", "accuracy", "physics_version"},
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
  if (doc.contains("stop")) scene.stop = parse_stop(doc.at("stop"));
  if (scene.stop.rule == StopRuleKind::static_packing && scene.f != 0.0) {
    refuse("stop.rule", "stop.rule \"static\" relaxes a packing at rest and needs f = 0, got f = " +
                            format_number(scene.f) + " (a forced run needs \"steady\", \"fixed\" or \"classify\")");
  }
  if (doc.contains("max_time"))
    scene.max_time = read_in_range(doc, "max_time", "max_time", 0.0, SceneLimits::time_max, true);
  if (doc.contains("threads"))
    scene.threads = static_cast<int>(read_integer(doc, "threads", "threads", 1, SceneLimits::threads_max));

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
  const char* rule = scene.stop.rule == StopRuleKind::steady           ? "steady"
                     : scene.stop.rule == StopRuleKind::classify       ? "classify"
                     : scene.stop.rule == StopRuleKind::static_packing ? "static"
                                                                       : "fixed";
  json stop = {{"rule", rule}};
  if (scene.stop.rule == StopRuleKind::static_packing) {
    // Written only when set: {"rule": "static"} is the relaxed placement.
    if (scene.stop.static_after_preparation) stop["prepare"] = true;
    if (scene.stop.max_iterations != k_default_fire_max_iterations) stop["max_iterations"] = scene.stop.max_iterations;
  } else if (scene.stop.rule != StopRuleKind::fixed) {
    stop["rel_tol"] = canonical_number(scene.stop.rel_tol);
    stop["balance_tol"] = canonical_number(scene.stop.balance_tol);
    // Written only when not the default, so the identity of every earlier classify scene stays.
    if (scene.stop.stop_on_below_only) stop["stop_on"] = "below";
  } else {
    stop["time"] = canonical_number(scene.stop.time);
  }
  return json{{"phi0", canonical_number(scene.phi0)},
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
}

std::string canonical_text(const Scene& scene) { return canonical_json(scene).dump(); }

std::string scene_hash(const Scene& scene) { return hash128_hex(canonical_text(scene)); }

std::string family_text(const Scene& scene) {
  nlohmann::json family = canonical_json(scene);
  family.erase("f");
  family.erase("stop");
  family.erase("max_time");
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
