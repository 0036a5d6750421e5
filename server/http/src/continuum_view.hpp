// The continuum endpoints: POST /v1/continuum (the model alone) and GET /v1/sweeps/{id}/continuum
// (the model fitted to a sweep). Bodies in schema/continuum.schema.json, docs/api.md.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "jamflow/analysis/continuum_fit.hpp"
#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/job_points.hpp"

namespace jamflow::http {

// POST /v1/continuum: {mu_s, mu_2, I_0, B, phi_c, phi0, H, f} required, rho_s (4/pi), d
// ((1 + s)/2 = 1.2), dilatancy (0) optional. Throws RequestError(400, field) for a missing,
// unknown or out-of-range field, RequestError(422, "f") when no steady flow exists at f.
nlohmann::json continuum_model_json(const nlohmann::json& request);

// Options of GET /v1/sweeps/{id}/continuum.
struct ContinuumQuery {
  analysis::LocalRheologyOptions rheology;
  bool use_rheology = true;  // fit the local mu(I) points (else Q(f) alone)
  bool use_flux = true;      // fit Q(f) (else the local points alone)
  // Eq:BC is u(+-H/2) = 0. With slip_measured the boundary condition is each result's measured
  // wall velocity u_wall (each side's first two bins extrapolated to the plate, averaged): the
  // model's Q is then
  // Q(f) + rho_s phi0 H u_wall, so the fit sees Q - rho_s phi0 H u_wall.
  bool slip_measured = false;
};

// ?min_I=, ?plate_bins=, ?use=all|flux|rheology, ?slip=none|measured; RequestError(400, field)
// when out of range.
ContinuumQuery continuum_query(const httplib::Request& req);

// Every job of the group (root and fc_search children), each once.
std::vector<store::JobInfo> group_jobs(store::JobStore& store, const sweep::SweepGroup& group);

// The fit of mu_s, mu_2, I_0 to the sweep's finished results, the predicted f_c and Q(f) beside
// the measured ones per (phi0, H), and the local mu(I) points used.
nlohmann::json continuum_sweep_json(std::int64_t sweep_id, const std::vector<store::JobInfo>& jobs,
                                    const ContinuumQuery& query);

// The fitted model of a sweep, for the f_c search's first bracket (fitted_fc_estimate):
// nullopt when the fit is not ok.
struct FittedContinuum {
  analysis::ContinuumParams params;
  analysis::ContinuumFit fit;
};
std::optional<FittedContinuum> fit_sweep_continuum(const std::vector<store::JobInfo>& jobs,
                                                   const ContinuumQuery& query = {});
// The hook for the f_c search's first bracket: the fitted model's f_c for (phi0, H) with
// Pi(phi0) = Pi (the plug yielding at the plates, = Eq:fc with the fitted mu_s); nullopt when
// phi0 is not above the model's phi_c or Pi is not positive. Today `jamflow submit --fc-search
// --mu-s-from SWEEP` reaches the same f_est through fc_search.mu_s, with no server change.
std::optional<double> fitted_fc_estimate(const FittedContinuum& model, double phi0, double H, double Pi);

}  // namespace jamflow::http
