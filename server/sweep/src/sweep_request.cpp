// Validation and expansion of sweep requests.
#include "jamflow/sweep/sweep_request.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "jamflow/scene.hpp"
#include "jamflow/sweep/invalid_request.hpp"

namespace jamflow::sweep {

namespace {

using nlohmann::json;

[[noreturn]] void refuse(const std::string& field, const std::string& message) { throw InvalidRequest(field, message); }

std::string number_text(double x) {
  std::ostringstream out;
  out.precision(12);
  out << x;
  return out.str();
}

void refuse_unknown_keys(const json& doc, const std::set<std::string>& allowed, const std::string& prefix) {
  for (const auto& item : doc.items()) {
    if (allowed.contains(item.key())) continue;
    std::string list;
    for (const auto& key : allowed) list += (list.empty() ? "" : ", ") + key;
    refuse(prefix + item.key(), "unknown field '" + prefix + item.key() + "' (allowed: " + list + ")");
  }
}

const json& require_array(const json& request, const std::string& key, std::size_t max_items) {
  if (!request.contains(key))
    refuse(key, key + " is required: a list of 1 to " + std::to_string(max_items) + " numbers");
  const json& value = request.at(key);
  if (!value.is_array() || value.empty() || value.size() > max_items) {
    refuse(key, key + " must be a list of 1 to " + std::to_string(max_items) + " values");
  }
  return value;
}

double read_number(const json& doc, const std::string& key, const std::string& field, double lo, double hi,
                   bool lo_open) {
  const json& value = doc.at(key);
  if (!value.is_number()) refuse(field, field + " must be a number, got " + std::string(value.type_name()));
  const double x = value.get<double>();
  const bool below = lo_open ? !(x > lo) : !(x >= lo);
  if (!std::isfinite(x) || below || !(x <= hi)) {
    refuse(field, field + " must be in " + (lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) +
                      "], got " + number_text(x));
  }
  return x;
}

std::int64_t read_integer(const json& doc, const std::string& key, const std::string& field, std::int64_t lo,
                          std::int64_t hi) {
  const json& value = doc.at(key);
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!value.is_number_integer()) refuse(field, field + " must be an integer in " + range);
  if (value.is_number_unsigned() && value.get<std::uint64_t>() > static_cast<std::uint64_t>(hi)) {
    refuse(field, field + " must be an integer in " + range);
  }
  const auto n = value.get<std::int64_t>();
  if (n < lo || n > hi) refuse(field, field + " must be an integer in " + range + ", got " + std::to_string(n));
  return n;
}

// One axis of the product: its values after expansion, and for each the request field that
// gave it ("phi0[2]", "f_range"), for error messages.
struct Axis {
  std::vector<json> values;
  std::vector<std::string> sources;
};

// A range object {min, max, count, spacing} at `field`, expanded by expand_f_range (the one
// expansion of every route: the CLI sends ranges, never their numbers). Bounds are the
// kernel's to judge per scene, except [lo, hi] when given (f_range keeps its own).
std::vector<double> expand_range(const json& range, const std::string& field, double lo, double hi) {
  if (!range.is_object()) refuse(field, field + " must be a number or a range object {min, max, count, spacing}");
  refuse_unknown_keys(range, {"min", "max", "count", "spacing"}, field + ".");
  for (const char* key : {"min", "max", "count"}) {
    if (!range.contains(key)) refuse(field + "." + key, field + "." + key + " is required");
  }
  const double min = read_number(range, "min", field + ".min", lo, hi, false);
  const double max = read_number(range, "max", field + ".max", lo, hi, false);
  if (max < min)
    refuse(field + ".max",
           field + ".max must be >= " + field + ".min (" + number_text(min) + "), got " + number_text(max));
  const std::int64_t count = read_integer(range, "count", field + ".count", 1, 10000);
  bool log_spacing = true;
  if (range.contains("spacing")) {
    const json& spacing = range.at("spacing");
    if (!spacing.is_string() || (spacing != "log" && spacing != "lin")) {
      refuse(field + ".spacing", field + ".spacing must be \"log\" or \"lin\"");
    }
    log_spacing = spacing == "log";
  }
  if (log_spacing && !(min > 0.0))
    refuse(field + ".min", field + ".min must be > 0 for log spacing, got " + number_text(min));
  return expand_f_range(min, max, count, log_spacing);
}

// A list whose items are numbers or range objects.
Axis parse_axis(const json& request, const std::string& key, std::size_t max_items) {
  Axis axis;
  const json& items = require_array(request, key, max_items);
  for (std::size_t i = 0; i < items.size(); ++i) {
    const std::string field = key + "[" + std::to_string(i) + "]";
    if (items[i].is_object()) {
      const double unbounded = std::numeric_limits<double>::max();
      for (const double value : expand_range(items[i], field, -unbounded, unbounded)) {
        axis.values.emplace_back(value);
        axis.sources.push_back(field);
      }
    } else {
      axis.values.push_back(items[i]);
      axis.sources.push_back(field);
    }
  }
  return axis;
}

Axis parse_forces(const json& request) {
  if (request.contains("f")) return parse_axis(request, "f", 10000);
  Axis axis;
  for (const double f : expand_range(request.at("f_range"), "f_range", 0.0, SceneLimits::f_max)) {
    axis.values.emplace_back(f);
    axis.sources.emplace_back("f_range");
  }
  return axis;
}

// Maps a scene field the kernel refused to the request field that supplied it.
std::string request_field(const std::string& scene_field, const Axis& phi0, std::size_t i, const Axis& H, std::size_t j,
                          const Axis& f, std::size_t k, std::size_t l) {
  if (scene_field == "phi0") return phi0.sources[i];
  if (scene_field == "H") return H.sources[j];
  if (scene_field == "f") return f.sources[k];
  if (scene_field == "seed") return "seeds[" + std::to_string(l) + "]";
  if (scene_field.empty()) return "defaults";
  return "defaults." + scene_field;
}

}  // namespace

FcSearchRequest parse_fc_search(const json& doc, const json* seeds) {
  if (!doc.is_object()) refuse("fc_search", "fc_search must be an object like {\"ci\": 0.1}");
  refuse_unknown_keys(doc,
                      {"method", "ci", "rel_tol", "mu_s", "bracket_factor", "f_min", "f_max", "max_jobs", "classify",
                       "confirm_f_c", "extend_unsettled", "forces_per_round", "onset", "pi_job", "placement",
                       "prep_force_factor", "replicas"},
                      "fc_search.");
  FcSearchRequest out;
  auto& o = out.options;
  static const char* const bisection_keys[] = {"rel_tol",          "bracket_factor",   "confirm_f_c",
                                               "extend_unsettled", "forces_per_round", "onset",
                                               "placement",        "replicas",         "prep_force_factor"};
  const char* bisection_key = nullptr;
  for (const char* key : bisection_keys) {
    if (doc.contains(key) && !bisection_key) bisection_key = key;
  }
  using Method = FcSearchRequest::Method;
  if (doc.contains("method")) {
    const json& method = doc.at("method");
    const std::string text = method.is_string() ? method.get<std::string>() : std::string();
    if (text == method_name(Method::f50)) {
      out.method = Method::f50;
    } else if (text == method_name(Method::bisection)) {
      out.method = Method::bisection;
    } else {
      refuse("fc_search.method", "fc_search.method must be \"f50\" or \"bisection\"");
    }
  } else if (bisection_key) {
    out.method = Method::bisection;
  }
  if (out.method == Method::f50) {
    if (bisection_key) {
      refuse(std::string("fc_search.") + bisection_key, std::string("fc_search.") + bisection_key +
                                                            " belongs to method \"bisection\"; the f50 method takes " +
                                                            "ci, max_jobs, mu_s, classify, f_min, f_max and pi_job");
    }
    if (doc.contains("ci")) {
      out.design.ci = read_number(doc, "ci", "fc_search.ci", search::k_ci_min, search::k_ci_max, false);
    }
  } else if (doc.contains("ci")) {
    refuse("fc_search.ci", "fc_search.ci belongs to method \"f50\"; the bisection takes rel_tol");
  }
  if (doc.contains("rel_tol")) o.rel_tol = read_number(doc, "rel_tol", "fc_search.rel_tol", 1e-4, 1.0, false);
  if (doc.contains("mu_s")) out.mu_s = read_number(doc, "mu_s", "fc_search.mu_s", 0.0, 10.0, true);
  if (doc.contains("bracket_factor")) {
    o.bracket_factor = read_number(doc, "bracket_factor", "fc_search.bracket_factor", 1.0, 100.0, true);
  }
  if (doc.contains("f_min")) o.f_min = read_number(doc, "f_min", "fc_search.f_min", 0.0, SceneLimits::f_max, true);
  if (doc.contains("f_max")) o.f_max = read_number(doc, "f_max", "fc_search.f_max", 0.0, SceneLimits::f_max, true);
  if (!(o.f_max > o.f_min)) {
    refuse("fc_search.f_max",
           "fc_search.f_max must exceed fc_search.f_min (" + number_text(o.f_min) + "), got " + number_text(o.f_max));
  }
  if (doc.contains("max_jobs"))
    o.max_jobs = static_cast<int>(read_integer(doc, "max_jobs", "fc_search.max_jobs", 2, 1000));
  out.design.max_jobs = doc.contains("max_jobs") ? o.max_jobs : out.design.max_jobs;
  out.design.f_min = o.f_min > 0.0 ? o.f_min : out.design.f_min;
  out.design.f_max = o.f_max;
  if (out.method == Method::f50) {
    o.max_jobs = out.design.max_jobs;  // the sweep's job cap reads options.max_jobs
    if (seeds) {
      for (std::size_t l = 0; l < seeds->size(); ++l) {
        const json& seed = (*seeds)[l];
        if (!seed.is_number_unsigned()) {
          refuse("seeds[" + std::to_string(l) + "]",
                 "seeds[" + std::to_string(l) + "] must be an integer in [0, 2^53]");
        }
        out.seed_pool.push_back(seed.get<std::uint64_t>());
      }
      std::set<std::uint64_t> distinct(out.seed_pool.begin(), out.seed_pool.end());
      if (distinct.size() != out.seed_pool.size()) refuse("seeds", "the seeds of an f50 fc_search must be distinct");
      if (out.seed_pool.size() < 2) {
        refuse("seeds", "an f50 fc_search draws a fresh seed for every run: give at least 2 seeds (each run takes "
                        "one), or none for the pool 1.." +
                            std::to_string(out.design.max_jobs));
      }
    } else {
      for (int k = 1; k <= out.design.max_jobs; ++k) out.seed_pool.push_back(static_cast<std::uint64_t>(k));
    }
  }
  if (doc.contains("classify")) {
    if (!doc.at("classify").is_boolean()) refuse("fc_search.classify", "fc_search.classify must be true or false");
    out.classify = doc.at("classify").get<bool>();
  }
  if (doc.contains("confirm_f_c")) {
    if (!doc.at("confirm_f_c").is_boolean())
      refuse("fc_search.confirm_f_c", "fc_search.confirm_f_c must be true or false");
    out.confirm_f_c = doc.at("confirm_f_c").get<bool>();
  }
  if (doc.contains("extend_unsettled")) {
    if (!doc.at("extend_unsettled").is_boolean()) {
      refuse("fc_search.extend_unsettled", "fc_search.extend_unsettled must be true or false");
    }
    out.extend_unsettled = doc.at("extend_unsettled").get<bool>();
  }
  if (doc.contains("replicas")) {
    out.replicas = static_cast<int>(read_integer(doc, "replicas", "fc_search.replicas", 0, k_max_replicas));
  }
  if (doc.contains("onset")) {
    if (!doc.at("onset").is_boolean()) refuse("fc_search.onset", "fc_search.onset must be true or false");
    out.onset = doc.at("onset").get<bool>();
  }
  if (doc.contains("forces_per_round")) {
    out.forces_per_round = static_cast<int>(read_integer(doc, "forces_per_round", "fc_search.forces_per_round", 0, 16));
  }
  if (doc.contains("placement")) {
    const json& placement = doc.at("placement");
    const std::string text = placement.is_string() ? placement.get<std::string>() : std::string();
    using analysis::FcPlacement;
    if (text == analysis::fc_placement_name(FcPlacement::interpolate)) {
      o.placement = FcPlacement::interpolate;
    } else if (text == analysis::fc_placement_name(FcPlacement::bisect)) {
      o.placement = FcPlacement::bisect;
    } else {
      refuse("fc_search.placement", "fc_search.placement must be \"interpolate\" or \"bisect\"");
    }
  }
  if (doc.contains("prep_force_factor")) {
    out.prep_force_factor = read_number(doc, "prep_force_factor", "fc_search.prep_force_factor",
                                        k_prep_force_factor_min, k_prep_force_factor_max, false);
  }
  if (doc.contains("pi_job")) {
    const json& pi_job = doc.at("pi_job");
    const std::string text = pi_job.is_string() ? pi_job.get<std::string>() : std::string();
    using PiJob = FcSearchRequest::PiJob;
    if (text == pi_job_name(PiJob::relaxation)) {
      out.pi_job = PiJob::relaxation;
    } else if (text == pi_job_name(PiJob::static_run)) {
      out.pi_job = PiJob::static_run;
    } else {
      refuse("fc_search.pi_job", "fc_search.pi_job must be \"relaxation\" or \"static_run\"");
    }
  }
  return out;
}

std::vector<double> expand_f_range(double min, double max, std::int64_t count, bool log_spacing) {
  std::vector<double> out;
  if (count == 1) return {min};
  for (std::int64_t i = 0; i < count; ++i) {
    const double t = static_cast<double>(i) / static_cast<double>(count - 1);
    double f = log_spacing ? std::exp(std::log(min) + t * (std::log(max) - std::log(min))) : min + t * (max - min);
    if (i == 0) f = min;
    if (i == count - 1) f = max;
    out.push_back(f);
  }
  return out;
}

std::string make_scene(const json& defaults, const json& phi0, const json& H, const json& f, const json& seed) {
  json doc = defaults;
  doc["phi0"] = phi0;
  doc["H"] = H;
  doc["f"] = f;
  doc["seed"] = seed;
  return canonical_text(parse_scene(doc));
}

SweepPlan parse_sweep_request(const json& request, std::int64_t max_jobs) {
  if (!request.is_object()) refuse("", "a sweep request must be a JSON object");
  refuse_unknown_keys(request,
                      {"name", "phi0", "H", "f", "f_range", "fc_search", "defaults", "seeds", "priority",
                       "max_attempts", "pressure_jobs"},
                      "");
  SweepPlan plan;
  if (request.contains("name")) {
    const json& name = request.at("name");
    // Characters, not bytes: the parser has checked the text is UTF-8, so count non-continuation bytes.
    const auto characters = [](const std::string& text) {
      return std::count_if(text.begin(), text.end(),
                           [](char c) { return (static_cast<unsigned char>(c) & 0xC0U) != 0x80U; });
    };
    if (!name.is_string() || name.get<std::string>().empty() || characters(name.get<std::string>()) > 200) {
      refuse("name", "name must be a string of 1 to 200 characters");
    }
    plan.name = name.get<std::string>();
  }
  const Axis phi0s = parse_axis(request, "phi0", 1000);
  const Axis Hs = parse_axis(request, "H", 1000);
  const int force_keys = static_cast<int>(request.contains("f")) + static_cast<int>(request.contains("f_range")) +
                         static_cast<int>(request.contains("fc_search"));
  if (force_keys != 1) refuse("f", "give exactly one of f, f_range or fc_search");
  if (request.contains("priority"))
    plan.priority = static_cast<int>(read_integer(request, "priority", "priority", 0, 1000));
  if (request.contains("max_attempts")) {
    plan.max_attempts = static_cast<int>(read_integer(request, "max_attempts", "max_attempts", 1, 100));
  }
  if (request.contains("defaults")) {
    const json& defaults = request.at("defaults");
    if (!defaults.is_object()) refuse("defaults", "defaults must be an object of scene fields");
    // Any other key is the kernel's to judge (parse_scene refuses unknown ones, named
    // "defaults.<key>"), so new scene fields reach the API without a change here.
    for (const char* own : {"phi0", "H", "f", "seed"}) {
      if (defaults.contains(own)) {
        refuse(std::string("defaults.") + own, std::string("defaults.") + own + " is not allowed: give " +
                                                   (std::string(own) == "seed" ? "seeds" : own) +
                                                   " as a top-level list");
      }
    }
    plan.defaults = defaults;
  }
  if (request.contains("pressure_jobs")) {
    const json& kind = request.at("pressure_jobs");
    if (!kind.is_string() || (kind != "static" && kind != "dynamic")) {
      refuse("pressure_jobs", "pressure_jobs must be \"static\" (f = 0 jobs are FIRE relaxations, stop.rule static) "
                              "or \"dynamic\" (the default: f = 0 jobs take defaults.stop and run dynamics)");
    }
    if (request.contains("fc_search")) {
      refuse("pressure_jobs", "pressure_jobs is for force grids; an fc_search has its own Pi job (fc_search.pi_job)");
    }
    plan.static_pressure_jobs = kind == "static";
  }
  json seeds = json::array({1});
  if (request.contains("seeds")) seeds = require_array(request, "seeds", request.contains("fc_search") ? 1000 : 100);
  if (request.contains("fc_search")) {
    plan.fc_search = parse_fc_search(request.at("fc_search"), request.contains("seeds") ? &seeds : nullptr);
    if (plan.fc_search->method == FcSearchRequest::Method::f50) {
      // The f = 0 job that measures Pi(phi0) runs on the pool's first seed.
      seeds = json::array({plan.fc_search->seed_pool.front()});
    } else if (seeds.size() != 1) {
      refuse("seeds", "a bisection fc_search takes exactly one seed, got " + std::to_string(seeds.size()));
    }
    if (plan.fc_search->prep_force_factor && plan.defaults.contains("prep_force")) {
      refuse("fc_search.prep_force_factor",
             "fc_search.prep_force_factor sets each series' prep_force from its continuum estimate: give it or "
             "defaults.prep_force, not both");
    }
  }

  const Axis forces = plan.fc_search ? Axis{{json(0.0)}, {"fc_search"}} : parse_forces(request);
  // The search's f = 0 job measures Pi(phi0); under pi_job relaxation it stops right after the
  // family's preparation (FcSearchRequest::pi_job).
  json scene_defaults = plan.defaults;
  if (plan.fc_search && plan.fc_search->pi_job == FcSearchRequest::PiJob::relaxation) {
    scene_defaults["stop"] = {{"rule", "fixed"}, {"time", k_pi_job_production_time}};
  }
  // Under prep_force_factor the forced jobs prepare at K f_est, which this job's Pi gives: its
  // own preparation flow at the scene default would be computed for nothing.
  if (plan.fc_search && plan.fc_search->prep_force_factor) scene_defaults["prep_time"] = 0.0;
  const auto series = static_cast<std::int64_t>(phi0s.values.size() * Hs.values.size());
  const std::int64_t jobs = series * static_cast<std::int64_t>(forces.values.size() * seeds.size());
  if (jobs > max_jobs) {
    throw InvalidRequest(std::nullopt, "the sweep expands to " + std::to_string(jobs) +
                                           " jobs (phi0 x H x f x seeds), more than the " + "server's maximum of " +
                                           std::to_string(max_jobs) + " per sweep");
  }
  if (plan.fc_search && series * (plan.fc_search->options.max_jobs + 1) > max_jobs) {
    throw InvalidRequest("fc_search.max_jobs",
                         "the fc_search may run up to " + std::to_string(series) + " x (fc_search.max_jobs + 1) = " +
                             std::to_string(series * (plan.fc_search->options.max_jobs + 1)) +
                             " jobs, more than the server's maximum of " + std::to_string(max_jobs) + " per sweep");
  }

  plan.seeds.clear();
  for (std::size_t l = 0; l < seeds.size(); ++l) {
    const json& seed = seeds[l];
    if (!seed.is_number_integer() ||
        (seed.is_number_integer() && !seed.is_number_unsigned() && seed.get<std::int64_t>() < 0)) {
      refuse("seeds[" + std::to_string(l) + "]", "seeds[" + std::to_string(l) + "] must be an integer in [0, 2^53]");
    }
    plan.seeds.push_back(seed.get<std::uint64_t>());
  }
  // The search's forced jobs take the request's defaults as they are (the f = 0 job's stop and,
  // under prep_force_factor, its prep_time are the search's own): checked here once per
  // (phi0, H), at f_max, so a bad default is refused by name now and not on every later pass.
  if (plan.fc_search) {
    if (plan.fc_search->prep_force_factor && plan.defaults.contains("prep_time") &&
        plan.defaults.at("prep_time").is_number() && plan.defaults.at("prep_time").get<double>() == 0.0) {
      refuse("defaults.prep_time", "defaults.prep_time 0 means no preparation flow, which leaves "
                                   "fc_search.prep_force_factor nothing to set: give prep_time > 0 or drop the factor");
    }
    const Axis forced{{json(plan.fc_search->options.f_max)}, {"fc_search.f_max"}};
    for (std::size_t i = 0; i < phi0s.values.size(); ++i) {
      for (std::size_t j = 0; j < Hs.values.size(); ++j) {
        try {
          (void)make_scene(plan.defaults, phi0s.values[i], Hs.values[j], forced.values[0], seeds[0]);
        } catch (const SceneError& e) {
          refuse(request_field(e.field(), phi0s, i, Hs, j, forced, 0, 0), e.what());
        }
      }
    }
  }
  json static_defaults = scene_defaults;
  static_defaults["stop"] = {{"rule", "static"}};
  plan.scenes.reserve(static_cast<std::size_t>(jobs));
  for (std::size_t i = 0; i < phi0s.values.size(); ++i) {
    for (std::size_t j = 0; j < Hs.values.size(); ++j) {
      for (std::size_t k = 0; k < forces.values.size(); ++k) {
        for (std::size_t l = 0; l < seeds.size(); ++l) {
          try {
            const bool at_rest =
                plan.static_pressure_jobs && forces.values[k].is_number() && forces.values[k].get<double>() == 0.0;
            plan.scenes.push_back(make_scene(at_rest ? static_defaults : scene_defaults, phi0s.values[i], Hs.values[j],
                                             forces.values[k], seeds[l]));
          } catch (const SceneError& e) {
            refuse(request_field(e.field(), phi0s, i, Hs, j, forces, k, l), e.what());
          }
        }
      }
    }
  }
  return plan;
}

std::optional<FcSearchRequest> stored_fc_search(const nlohmann::json& request) {
  if (!request.is_object() || !request.contains("fc_search")) return std::nullopt;
  try {
    // Validated at submit; read again.
    FcSearchRequest out =
        parse_fc_search(request.at("fc_search"), request.contains("seeds") ? &request.at("seeds") : nullptr);
    if (request.contains("defaults") && request.at("defaults").is_object() &&
        request.at("defaults").contains("max_time") && request.at("defaults").at("max_time").is_number()) {
      out.max_time = request.at("defaults").at("max_time").get<double>();
    }
    return out;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace jamflow::sweep
