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

namespace {

// The options removed with the bisection method (2026-12-25) and since, each with what to use
// instead: a request that names one is refused with this, not as an unknown field.
struct RemovedOption {
  const char* key;
  const char* instead;
};
constexpr RemovedOption k_removed_options[] = {
    {"rel_tol", "give fc_search.ci, the relative half-width of f_c's 95 % interval at which the search stops"},
    {"bracket_factor", "the prior on f_50 spans f_est/30 to 30 f_est around the continuum estimate; move it with "
                       "fc_search.mu_s"},
    {"confirm_f_c", "f_c rests on every run's side, each a fresh seed; give fc_search.classify false to run every "
                    "job to the full steady rule"},
    {"extend_unsettled", "give defaults.max_time to let every run settle longer"},
    {"forces_per_round", "every round runs as many forces as there are free workers"},
    {"onset", "a run's steady Q near Q_th enters the estimate by itself"},
    {"placement", "each round places its forces where they shrink f_c's interval most"},
    {"replicas", "every run is a fresh seed (the request's seeds are the pool); give fc_search.max_jobs for more runs"},
    {"prep_force_factor", "give defaults.prep_force"},
    {"f_min", "the forces stay within f_est/30 to 30 f_est of the continuum estimate; move it with fc_search.mu_s"},
    {"f_max", "the forces stay within f_est/30 to 30 f_est of the continuum estimate; move it with fc_search.mu_s"},
};
// The keys only the bisection method took: a stored request with one of them is a bisection record.
constexpr const char* k_bisection_keys[] = {"rel_tol",          "bracket_factor",   "confirm_f_c",
                                            "extend_unsettled", "forces_per_round", "onset",
                                            "placement",        "replicas",         "prep_force_factor"};

void refuse_removed_options(const json& doc) {
  if (doc.contains("method")) {
    const json& method = doc.at("method");
    if (method == "bisection") {
      refuse("fc_search.method", "fc_search.method \"bisection\" was removed on 2026-12-25: f_c is f_50 over fresh "
                                 "seeds with its 95 % interval; give \"f50\" or leave method out");
    }
    if (method != k_fc_search_method) refuse("fc_search.method", "fc_search.method must be \"f50\"");
  }
  for (const RemovedOption& removed : k_removed_options) {
    if (!doc.contains(removed.key)) continue;
    const std::string field = std::string("fc_search.") + removed.key;
    const std::string key = removed.key;
    const bool bisection_only = std::any_of(std::begin(k_bisection_keys), std::end(k_bisection_keys),
                                            [&key](const char* k) { return key == k; });
    refuse(field, field +
                      (bisection_only ? " was removed with the bisection method on 2026-12-25: "
                                      : " was removed on 2026-12-25 (the search keeps six options): ") +
                      removed.instead);
  }
}

}  // namespace

FcSearchRequest parse_fc_search(const json& doc, const json* seeds) {
  if (!doc.is_object()) refuse("fc_search", "fc_search must be an object like {\"ci\": 0.1}");
  refuse_removed_options(doc);
  refuse_unknown_keys(doc, {"method", "ci", "max_jobs", "mu_s", "classify", "pi_job"}, "fc_search.");
  FcSearchRequest out;
  if (doc.contains("ci"))
    out.design.ci = read_number(doc, "ci", "fc_search.ci", search::k_ci_min, search::k_ci_max, false);
  if (doc.contains("mu_s")) out.mu_s = read_number(doc, "mu_s", "fc_search.mu_s", 0.0, 10.0, true);
  if (doc.contains("max_jobs")) {
    out.design.max_jobs = static_cast<int>(read_integer(doc, "max_jobs", "fc_search.max_jobs", 2, 1000));
  }
  out.design.f_max = SceneLimits::f_max;
  if (seeds) {
    for (std::size_t l = 0; l < seeds->size(); ++l) {
      const json& seed = (*seeds)[l];
      if (!seed.is_number_unsigned()) {
        refuse("seeds[" + std::to_string(l) + "]", "seeds[" + std::to_string(l) + "] must be an integer in [0, 2^53]");
      }
      out.seed_pool.push_back(seed.get<std::uint64_t>());
    }
    const std::set<std::uint64_t> distinct(out.seed_pool.begin(), out.seed_pool.end());
    if (distinct.size() != out.seed_pool.size()) refuse("seeds", "the seeds of an fc_search must be distinct");
    if (out.seed_pool.size() < 2) {
      refuse("seeds", "an fc_search draws a fresh seed for every run: give at least 2 seeds (each run takes one), or "
                      "none for the pool 1.." +
                          std::to_string(out.design.max_jobs));
    }
  } else {
    for (int k = 1; k <= out.design.max_jobs; ++k) out.seed_pool.push_back(static_cast<std::uint64_t>(k));
  }
  if (doc.contains("classify")) {
    if (!doc.at("classify").is_boolean()) refuse("fc_search.classify", "fc_search.classify must be true or false");
    out.classify = doc.at("classify").get<bool>();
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
    // The f = 0 job that measures Pi(phi0) runs on the pool's first seed.
    seeds = json::array({plan.fc_search->seed_pool.front()});
  }

  const Axis forces = plan.fc_search ? Axis{{json(0.0)}, {"fc_search"}} : parse_forces(request);
  // The search's f = 0 job measures Pi(phi0); under pi_job relaxation it stops right after the
  // family's preparation (FcSearchRequest::pi_job).
  json scene_defaults = plan.defaults;
  if (plan.fc_search && plan.fc_search->pi_job == FcSearchRequest::PiJob::relaxation) {
    scene_defaults["stop"] = {{"rule", "fixed"}, {"time", k_pi_job_production_time}};
  }
  const auto series = static_cast<std::int64_t>(phi0s.values.size() * Hs.values.size());
  const std::int64_t jobs = series * static_cast<std::int64_t>(forces.values.size() * seeds.size());
  if (jobs > max_jobs) {
    throw InvalidRequest(std::nullopt, "the sweep expands to " + std::to_string(jobs) +
                                           " jobs (phi0 x H x f x seeds), more than the " + "server's maximum of " +
                                           std::to_string(max_jobs) + " per sweep");
  }
  if (plan.fc_search && series * (plan.fc_search->design.max_jobs + 1) > max_jobs) {
    throw InvalidRequest("fc_search.max_jobs",
                         "the fc_search may run up to " + std::to_string(series) + " x (fc_search.max_jobs + 1) = " +
                             std::to_string(series * (plan.fc_search->design.max_jobs + 1)) +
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
  // The search's forced jobs take the request's defaults as they are (the f = 0 job's stop is
  // the search's own): checked here once per (phi0, H), at the largest force the design may
  // place, so a bad default is refused by name now and not on every later pass.
  if (plan.fc_search) {
    const Axis forced{{json(plan.fc_search->design.f_max)}, {"fc_search"}};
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
    // Validated at submit and read again, but read by today's rules: the options removed since
    // are left out (a stored f50 search's f_min and f_max; the prior then spans the default
    // range), and a bisection search is read as its record.
    const json& stored = request.at("fc_search");
    json doc = json::object();
    for (const char* key : {"ci", "max_jobs", "mu_s", "classify", "pi_job"}) {
      if (stored.contains(key)) doc[key] = stored.at(key);
    }
    const bool bisection = stored.value("method", std::string(k_fc_search_method)) == "bisection" ||
                           std::any_of(std::begin(k_bisection_keys), std::end(k_bisection_keys),
                                       [&](const char* key) { return stored.contains(key); });
    const json* seeds = request.contains("seeds") ? &request.at("seeds") : nullptr;
    FcSearchRequest out = parse_fc_search(doc, bisection ? nullptr : seeds);
    if (bisection) {
      // One seed (the bisection took exactly one): the pool its runs came from.
      out.bisection_record = true;
      out.seed_pool = {seeds && !seeds->empty() ? seeds->at(0).get<std::uint64_t>() : std::uint64_t{1}};
    }
    return out;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace jamflow::sweep
