// A sweep's finished jobs read as the continuum model's inputs (section IV of the paper): the
// measured runs, Pi(phi0) per channel, the fixed parameters and the points the fit of mu_s, mu_2,
// I_0 sees. No HTTP: GET /v1/sweeps/{id}/continuum (server/http/continuum_view) shapes the reply.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "jamflow/analysis/continuum_fit.hpp"
#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/job_points.hpp"

namespace jamflow::sweep {

// Which data the fit sees, and the boundary condition.
struct ContinuumOptions {
  analysis::LocalRheologyOptions rheology;
  bool use_rheology = true;  // fit the local mu(I) points (else Q(f) alone)
  bool use_flux = true;      // fit Q(f) (else the local points alone)
  // Eq:BC is u(+-H/2) = 0. With slip_measured the boundary condition is each result's measured
  // wall velocity u_wall (each side's first two bins extrapolated to the plate, averaged): the
  // model's Q is then Q(f) + rho_s phi0 H u_wall, so the fit sees Q - rho_s phi0 H u_wall.
  bool slip_measured = false;
};

// One finished, not unstable job, read for the fit.
struct ContinuumRun {
  std::int64_t job_id = 0;
  double phi0_requested = 0.0, phi0 = 0.0, H = 0.0, f = 0.0;  // phi0: the realised packing fraction
  double Q = 0.0, Q_err = 0.0, plate_pressure = 0.0;
  double production_time = std::numeric_limits<double>::quiet_NaN();  // NaN when the result does not say
  std::optional<double> Pi;  // the FIRE-relaxed plate pressure at f = 0, when positive
  std::string status;
  double u_wall = 0.0;  // u at the plates: wall_velocity_of(profile, H)
  double size_ratio = 0.0;
  analysis::ProfileColumns profile;
};

// Every done job with a result, less the unstable ones; the scene's own size_ratio, or the
// kernel's default when the stored scene omits it.
std::vector<ContinuumRun> continuum_runs(const std::vector<store::JobInfo>& jobs);

// u at the plates, z = +-H/2: the first two bins at each side extrapolated linearly to the
// plate, the two sides averaged, not below 0 (0 without a profile of at least 4 bins).
double wall_velocity_of(const analysis::ProfileColumns& columns, double H);

// u_wall at f, interpolated linearly between the runs' forces (constant beyond them); `sorted_by_f`
// is one channel's runs in increasing f. 0 for no run.
double wall_velocity_at(const std::vector<const ContinuumRun*>& sorted_by_f, double f);

struct ContinuumInputs {
  analysis::ContinuumFitInput input;
  std::map<std::pair<double, double>, double> Pi;  // by (phi0 realised, H)
  std::string pressure_source;                     // which measurement gave Pi, in words
  std::vector<std::int64_t> rheology_jobs;         // the job of each input.rheology point
  std::vector<ContinuumRun> runs;
};

// Pi(phi0) per channel: the FIRE-relaxed plate pressure at f = 0 (the quasi-static limit,
// Eq:p0) averaged over the channel's results, else the plate pressure of its f = 0 runs that
// flowed past the switch. B and phi_c: the sweep's static pressure fit (pressure_source.hpp) when
// its phi_c is below every phi0, else phi_c = smallest phi0 - 0.05 (at least 1e-3) and B = 1
// (they enter only through phi0 > phi_c). d = (1 + s)/2 with s the runs' mean size ratio. The
// flux points are every f > 0 run with a finite Q and a Pi (less rho_s phi0 H u_wall with
// slip_measured); the rheology points are those of local_rheology_points over each flowing run.
ContinuumInputs continuum_inputs(const std::vector<store::JobInfo>& jobs, const ContinuumOptions& options);

// Every job of the group (root and fc_search children), each once, less the replicas of a
// converged search's bracket ends (fc_search.replicas): near-duplicate runs one unit in the last
// place apart, which would move the measured f_c off the search's.
std::vector<store::JobInfo> group_jobs(store::JobStore& store, const SweepGroup& group);

// The fitted model of a sweep, for an f_c search's first bracket (fitted_fc_estimate):
// nullopt when the fit is not ok.
struct FittedContinuum {
  analysis::ContinuumParams params;
  analysis::ContinuumFit fit;
};
std::optional<FittedContinuum> fit_sweep_continuum(const std::vector<store::JobInfo>& jobs,
                                                   const ContinuumOptions& options = {});
// The fitted model's f_c for (phi0, H) with Pi(phi0) = Pi (the plug yielding at the plates,
// Eq:fc with the fitted mu_s); nullopt when phi0 is not in (phi_c, 1), or Pi or H not positive.
// Today `jamflow submit --fc-search --mu-s-from SWEEP` reaches the same f_est through
// fc_search.mu_s, with no server change.
std::optional<double> fitted_fc_estimate(const FittedContinuum& model, double phi0, double H, double Pi);

}  // namespace jamflow::sweep
