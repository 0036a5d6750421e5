// Response bodies (schema/responses.schema.json) built from the store and the analysis.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/store/job_store.hpp"
#include "job_points.hpp"

namespace jamflow::http {

nlohmann::json sweep_json(const SweepGroup& group, double now);
nlohmann::json flux_json(std::int64_t sweep_id, const std::vector<JobPoint>& points);
// search: the fc_search section (null for a grid sweep).
nlohmann::json fc_json(std::int64_t sweep_id, const std::vector<JobPoint>& points, nlohmann::json search);
nlohmann::json pressure_json(std::int64_t sweep_id, const std::vector<JobPoint>& points, std::optional<double> fit_min,
                             std::optional<double> fit_max);
// Throws RequestError(409, "phi_c") when phi_c is neither given nor fitted.
nlohmann::json collapse_json(std::int64_t sweep_id, const std::vector<JobPoint>& points, std::optional<double> phi_c,
                             double eps_max);
// GET /v1/sweeps/{id}/jobs: every listed job with its state, attempts, reason and key result fields.
nlohmann::json sweep_jobs_json(std::int64_t sweep_id, const std::vector<store::SweepJobRow>& jobs);
nlohmann::json job_json(const store::JobDetail& detail);
// Prometheus text format 0.0.4.
std::string metrics_text(store::JobStore& store);

}  // namespace jamflow::http
