// Response bodies (schema/responses.schema.json) built from the store and the analysis.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "jamflow/sweep/pressure_source.hpp"

namespace jamflow::http {

// `computed_steps`: JobStore::computed_particle_steps of the group (each family's preparation
// once), its particle_steps_done and the base of its ETA.
nlohmann::json sweep_json(const sweep::SweepGroup& group, double now, std::int64_t computed_steps);
nlohmann::json flux_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points);
// search: the fc_search section (null for a grid sweep).
nlohmann::json fc_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points, nlohmann::json search);
// GET /pressure: P per (phi0, H, seed) from `source` (pressure_source.hpp), the fits and
// threshold phi_c per H and combined, the finite-size fit of phi_c(H), and the moving runs.
nlohmann::json pressure_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points,
                             sweep::PressureSource source, std::optional<double> fit_min,
                             std::optional<double> fit_max);
// Where the collapse takes phi_c from when the query gives none: the f = 0 points of
// `pressure_points` (this sweep's own, or another sweep's: ?pressure_sweep=), their combined fit,
// or with `per_H` (the route's default when the query gives no phi_c) each H's own fit (H
// without one fall back to the combined phi_c).
struct PhiCSource {
  std::optional<double> query;
  const std::vector<sweep::JobPoint>* pressure_points = nullptr;  // null: the sweep's own points
  std::optional<std::int64_t> pressure_sweep;                     // reported back when set
  bool per_H = false;
  sweep::PressureSource source = sweep::PressureSource::static_relaxed;  // the pressure the fits read (?source=)
};
// Throws RequestError(409, "phi_c") when phi_c is neither given nor fitted.
nlohmann::json collapse_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points, const PhiCSource& phi_c,
                             double eps_max);
// GET /v1/sweeps/{id}/jobs: every listed job with its state, attempts, reason and key result fields.
nlohmann::json sweep_jobs_json(std::int64_t sweep_id, const std::vector<store::SweepJobRow>& jobs);
nlohmann::json job_json(const store::JobDetail& detail);
// Prometheus text format 0.0.4.
std::string metrics_text(store::JobStore& store);

}  // namespace jamflow::http
