// The API's resources, one file each; ApiServer installs them all in its one route table.
// A new endpoint is a handler in its resource's file (or a new file and one line here).
#pragma once

#include "api_context.hpp"
#include "route_table.hpp"

namespace jamflow::http {

// POST, GET /v1/sweeps; GET, DELETE /v1/sweeps/{id}; GET /v1/sweeps/{id}/jobs (sweep_routes.cpp).
void install_sweep_routes(RouteTable& routes, ApiContext& context);
// GET /v1/sweeps/{id}/flux|fc|pressure|collapse|continuum; POST /v1/continuum (analysis_routes.cpp).
void install_analysis_routes(RouteTable& routes, ApiContext& context);
// GET /v1/jobs/{id} (job_routes.cpp).
void install_job_routes(RouteTable& routes, ApiContext& context);
// GET /healthz, GET /metrics (health_routes.cpp).
void install_health_routes(RouteTable& routes, ApiContext& context);

}  // namespace jamflow::http
