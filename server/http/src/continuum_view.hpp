// The continuum endpoints: POST /v1/continuum (the model alone) and GET /v1/sweeps/{id}/continuum
// (the model fitted to a sweep). Bodies in schema/continuum.schema.json, docs/api.md.
#pragma once

#include <cstdint>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/continuum_inputs.hpp"

namespace jamflow::http {

// POST /v1/continuum: {mu_s, mu_2, I_0, B, phi_c, phi0, H, f} required, rho_s (4/pi), d
// ((1 + s)/2 = 1.2), dilatancy (0) optional. Throws RequestError(400, field) for a missing,
// unknown or out-of-range field, RequestError(422, "f") when no steady flow exists at f.
nlohmann::json continuum_model_json(const nlohmann::json& request);

// The options of GET /v1/sweeps/{id}/continuum from ?min_I=, ?plate_bins=, ?use=all|flux|rheology,
// ?slip=none|measured; RequestError(400, field) when out of range.
sweep::ContinuumOptions continuum_query(const httplib::Request& req);

// The fit of mu_s, mu_2, I_0 to the sweep's finished results (sweep::continuum_inputs), the
// predicted f_c and Q(f) beside the measured ones per (phi0, H), and the local mu(I) points used.
nlohmann::json continuum_sweep_json(std::int64_t sweep_id, const std::vector<store::JobInfo>& jobs,
                                    const sweep::ContinuumOptions& options);

}  // namespace jamflow::http
