// Which pressure each f = 0 job of a sweep gives P(phi0): the static pressure Pi of its FIRE-
// relaxed packing, or the dynamic plate pressure of an f = 0 run that arrested.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/pressure_fit.hpp"
#include "jamflow/sweep/job_points.hpp"

namespace jamflow::sweep {

// static_relaxed (query source=static, the default): per family (one (phi0, H, seed) placement),
// relaxed.plate_pressure, preferring a job of stop.rule "static" (lowest id) over the
// relaxation any other f = 0 job of the family recorded. arrested (source=arrested): the
// plate_pressure of the dynamic f = 0 runs whose jammed rule fired (status jammed).
enum class PressureSource { static_relaxed, arrested };
const char* pressure_source_name(PressureSource source);
// nullopt for anything but "static" or "arrested".
std::optional<PressureSource> parse_pressure_source(const std::string& text);
inline constexpr const char* k_pressure_source_values = "static, arrested";

struct PressureRow {
  const JobPoint* job = nullptr;  // the job whose pressure P is
  double P = 0.0, P_err = 0.0;
  // The dynamic f = 0 run of the same family, when it arrested: its plate pressure beside Pi.
  const JobPoint* arrested = nullptr;
};

struct PressureSelection {
  PressureSource source = PressureSource::static_relaxed;
  std::vector<PressureRow> rows;  // sorted by (H, phi0, seed, job id)
  // Dynamic f = 0 runs that ended still moving (any status but jammed): their plate pressure is
  // the kinetic pressure of a flow, not of a jammed packing, and enters no fit.
  std::vector<const JobPoint*> moving;
};

// Finished f = 0 jobs only (done, not unstable); a dynamic f = 0 job that stopped at the switch
// (an f_c search's Pi job, ended_at_the_switch) gives its Pi and is neither arrested nor moving.
PressureSelection select_pressure(const std::vector<JobPoint>& points, PressureSource source);

std::vector<analysis::PressurePoint> pressure_data(const std::vector<PressureRow>& rows);

}  // namespace jamflow::sweep
