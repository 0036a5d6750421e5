// The paper's figures from server answers: Q(f), f_c(phi0), P(phi0 - phi_c), both collapses,
// and velocity profiles u(z).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "svg_plot.hpp"

namespace jamflow::client {

// Q against f per (phi0, H), log-log (paper, Fig. Q_f). From a /flux answer.
Plot flux_plot(const nlohmann::json& flux);
// f_c against phi0 per H, log f_c (paper, Fig. f_phi). From an /fc answer.
Plot fc_plot(const nlohmann::json& fc);
// P at f = 0 against phi0 - phi_c per H, log-log, with the fit P = B (phi0 - phi_c) dashed
// (paper, Fig. Pi). From a /pressure answer; phi_c from its fit (or `phi_c` when given).
Plot pressure_plot(const nlohmann::json& pressure, std::optional<double> phi_c = std::nullopt);
// Q/(H^2 sqrt(phi0 - phi_c)) against f H/(phi0 - phi_c) per (phi0, H), log-log, with the
// onset master curve alpha (beta x - 1)^2 dashed when fitted (paper, Fig. f_c_Q_scalinng).
Plot flux_collapse_plot(const nlohmann::json& collapse);
// f_c H against phi0 - phi_c per H, log-log, with the fitted slope dashed (Fig. phi-phi_cH_VS_f_c).
Plot fc_collapse_plot(const nlohmann::json& collapse);
// u(z) of each finished job given (GET /v1/jobs/{id} answers), one series per job.
Plot profile_plot(const std::vector<nlohmann::json>& jobs);

// The legend label of a (phi0, H) pair: "(0.85, 20)".
std::string pair_label(double phi0, double H);
// First number stored under `key` in `doc`, searching objects depth-first (not arrays).
std::optional<double> find_number(const nlohmann::json& doc, const std::string& key);

}  // namespace jamflow::client
