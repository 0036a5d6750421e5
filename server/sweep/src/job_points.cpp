// Loading a sweep group's jobs and reading the result fields the analysis needs.
#include "jamflow/sweep/job_points.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

namespace jamflow::sweep {

namespace {

double number_or(const nlohmann::json& doc, const char* key, double fallback) {
  if (doc.is_object() && doc.contains(key) && doc.at(key).is_number()) return doc.at(key).get<double>();
  return fallback;
}

bool flag(const nlohmann::json& doc, const char* key) {
  return doc.contains(key) && doc.at(key).is_boolean() && doc.at(key).get<bool>();
}

}  // namespace

std::optional<std::int64_t> parent_of(const store::SweepInfo& sweep) { return sweep.parent_id; }

std::optional<SweepGroup> load_group(store::JobStore& store, std::int64_t sweep_id) {
  auto root = store.get_sweep(sweep_id);
  if (!root) return std::nullopt;
  SweepGroup group;
  group.root = *root;
  group.request = nlohmann::json::parse(root->request_json, nullptr, false);
  group.parent = parent_of(*root);
  if (group.fc_search()) group.children = store.list_child_sweeps(sweep_id);
  return group;
}

std::vector<SweepGroup> sweep_groups(std::vector<store::SweepInfo> sweeps) {
  std::map<std::int64_t, std::vector<store::SweepInfo>> children_of;  // by parent id
  std::vector<SweepGroup> groups;
  for (auto& sweep : sweeps) {
    if (const auto parent = parent_of(sweep)) {
      children_of[*parent].push_back(std::move(sweep));
      continue;
    }
    SweepGroup group;
    group.request = nlohmann::json::parse(sweep.request_json, nullptr, false);
    group.root = std::move(sweep);
    groups.push_back(std::move(group));
  }
  for (auto& group : groups) {
    const auto found = children_of.find(group.root.id);
    if (found == children_of.end() || !group.fc_search()) continue;
    group.children = std::move(found->second);
    // Newest first, as list_child_sweeps gives them.
    std::sort(group.children.begin(), group.children.end(), [](const auto& a, const auto& b) { return a.id > b.id; });
  }
  return groups;
}

namespace {

// The kernel's defaults of a scene that leaves a field out (a stored scene is canonical and
// names every field; these only answer for a row that does not).
const Scene k_scene_defaults{};
const std::string& default_stop_rule() {
  static const std::string rule = canonical_json(k_scene_defaults).at("stop").at("rule").get<std::string>();
  return rule;
}

}  // namespace

JobPoint to_point(const store::JobInfo& job) {
  JobPoint p;
  p.id = job.id;
  p.state = job.state;
  p.last_error = job.last_error;
  p.family_hash = job.family_hash;
  const auto scene = nlohmann::json::parse(job.scene_json, nullptr, false);
  p.phi0 = number_or(scene, "phi0", 0.0);
  p.phi0_realised = p.phi0;
  p.H = number_or(scene, "H", 0.0);
  p.f = number_or(scene, "f", 0.0);
  p.max_time = number_or(scene, "max_time", k_scene_defaults.max_time);
  if (scene.is_object() && scene.contains("seed") && scene.at("seed").is_number_unsigned()) {
    p.seed = scene.at("seed").get<std::uint64_t>();
  }
  p.stop_rule = default_stop_rule();
  if (scene.is_object() && scene.contains("stop") && scene.at("stop").is_object() &&
      scene.at("stop").contains("rule") && scene.at("stop").at("rule").is_string()) {
    p.stop_rule = scene.at("stop").at("rule").get<std::string>();
  }
  if (job.result_json.empty()) return p;
  const auto result = nlohmann::json::parse(job.result_json, nullptr, false);
  if (!result.is_object()) return p;
  p.has_result = true;
  if (result.contains("status") && result.at("status").is_string()) p.status = result.at("status").get<std::string>();
  if (result.contains("stop_reason") && result.at("stop_reason").is_string()) {
    p.stop_reason = result.at("stop_reason").get<std::string>();
  }
  p.drift = number_or(result, "drift", 0.0);
  p.phi0_realised = number_or(result, "phi0", p.phi0);
  p.Q = number_or(result, "Q", 0.0);
  p.Q_err = number_or(result, "Q_err", 0.0);
  p.P = number_or(result, "plate_pressure", 0.0);
  p.P_err = number_or(result, "plate_pressure_err", 0.0);
  p.production_time = number_or(result, "production_time", std::nan(""));
  if (result.contains("relaxed") && result.at("relaxed").is_object()) {
    const auto& relaxed = result.at("relaxed");
    if (relaxed.contains("plate_pressure") && relaxed.at("plate_pressure").is_number()) {
      p.Pi = relaxed.at("plate_pressure").get<double>();
    }
  }
  return p;
}

std::set<const JobPoint*> superseded_points(const std::vector<const JobPoint*>& series) {
  auto finished = [](const JobPoint* p) { return p->f > 0.0 && p->answered() && !p->replica; };
  auto time_of = [](const JobPoint* p) { return std::isnan(p->production_time) ? -1.0 : p->production_time; };
  auto ranks_above = [&](const JobPoint* a, const JobPoint* b) {
    if (a->classified() != b->classified()) return !a->classified();
    if (a->max_time != b->max_time) return a->max_time > b->max_time;
    return time_of(a) > time_of(b);
  };
  std::map<std::pair<double, std::uint64_t>, const JobPoint*> answer;  // by (f, seed)
  for (const auto* p : series) {
    if (!finished(p)) continue;
    auto [it, fresh] = answer.try_emplace({p->f, p->seed}, p);
    if (!fresh && ranks_above(p, it->second)) it->second = p;
  }
  std::set<const JobPoint*> out;
  for (const auto* p : series) {
    if (!finished(p)) continue;
    const JobPoint* best = answer.at({p->f, p->seed});
    // Classified runs at a force without a full-rule run all answer (as before: one per force
    // in a search); a full-rule answer supersedes every other run there.
    if (best != p && !(best->classified() && p->classified())) out.insert(p);
  }
  return out;
}

std::vector<double> unsettled_bracket_ends(const std::vector<const JobPoint*>& series, std::optional<double> f_low,
                                           std::optional<double> f_high) {
  std::vector<double> out;
  for (const auto& end : {f_low, f_high}) {
    if (!end) continue;
    const bool unsettled =
        std::any_of(series.begin(), series.end(), [&](const JobPoint* p) { return p->f == *end && p->unsettled(); });
    if (unsettled) out.push_back(*end);
  }
  return out;
}

std::set<std::tuple<double, double, double>> replica_forces(const SweepGroup& group) {
  // The scene's phi0, H and f are the numbers the force entry names, bit for bit (both written
  // from the same doubles; canonical numbers round-trip).
  std::set<std::tuple<double, double, double>> out;
  for (const auto& child : group.children) {
    const auto request = nlohmann::json::parse(child.request_json, nullptr, false);
    if (!request.is_object() || !request.contains("forces") || !request.at("forces").is_array()) continue;
    for (const auto& force : request.at("forces")) {
      if (!force.is_object() || !flag(force, "replica")) continue;
      out.insert({number_or(force, "phi0", 0.0), number_or(force, "H", 0.0), number_or(force, "f", 0.0)});
    }
  }
  return out;
}

std::vector<JobPoint> load_points(store::JobStore& store, const SweepGroup& group) {
  std::vector<JobPoint> points;
  std::map<std::int64_t, std::size_t> index_of;  // job id -> its point
  // A child sweep's force entries say which forces are replicas (a stored bisection search's);
  // they name the jobs of that child sweep, matched by (phi0, H, f): a force of one round is one
  // job per series.
  auto add = [&](std::int64_t sweep_id, const nlohmann::json& forces) {
    std::map<std::tuple<double, double, double>, bool> replica;
    if (forces.is_array()) {
      for (const auto& force : forces) {
        if (!force.is_object()) continue;
        bool& r = replica[{number_or(force, "phi0", -1.0), number_or(force, "H", -1.0), number_or(force, "f", -1.0)}];
        r = r || flag(force, "replica");
      }
    }
    for (const auto& job : store.sweep_jobs(sweep_id)) {
      auto [it, fresh] = index_of.try_emplace(job.id, points.size());
      if (fresh) points.push_back(to_point(job));
      JobPoint& p = points[it->second];
      const auto found = replica.find({p.phi0, p.H, p.f});
      if (found != replica.end()) p.replica = p.replica || found->second;
    }
  };
  // Round by round, as the search submitted them: the root, then each child sweep (one round)
  // in the order it was made. Not by job id: a job reused from an earlier sweep of the same
  // scene keeps its older id.
  add(group.root.id, nullptr);
  std::vector<const store::SweepInfo*> children;
  for (const auto& child : group.children) children.push_back(&child);
  std::sort(children.begin(), children.end(), [](const auto* a, const auto* b) { return a->id < b->id; });
  for (const auto* child : children) {
    const auto request = nlohmann::json::parse(child->request_json, nullptr, false);
    static const nlohmann::json no_forces;
    add(child->id, request.is_object() && request.contains("forces") ? request.at("forces") : no_forces);
  }
  return points;
}

std::map<std::pair<double, double>, std::vector<const JobPoint*>>
points_by_series(const std::vector<JobPoint>& points) {
  std::map<std::pair<double, double>, std::vector<const JobPoint*>> out;
  for (const auto& p : points) out[{p.phi0, p.H}].push_back(&p);
  return out;
}

}  // namespace jamflow::sweep
