// The continuum verbs' output: tables of the model and of the sweep fit, and their SVG plots.
#pragma once

#include <nlohmann/json.hpp>

#include "report.hpp"
#include "svg_plot.hpp"

namespace jamflow::client {

// `jamflow model`: the solution's numbers beside the paper's asymptotics (POST /v1/continuum
// answer); with `profile` a table of z, u, sigma, mu, phi, shear_rate.
Report model_report(const nlohmann::json& answer, bool profile);
// `jamflow continuum SWEEP`: the fitted mu_s, mu_2, I_0 with errors, f_c measured and predicted
// per (phi0, H), and every measured Q beside the model's (GET /v1/sweeps/{id}/continuum answer).
Report continuum_report(const nlohmann::json& answer);
// Q against f per (phi0, H), log-log: measured points and the fitted model's curve dashed.
Plot continuum_flux_plot(const nlohmann::json& answer);
// mu against I: the local points used by the fit and the fitted mu(I) dashed (inverse of Eq:mcI).
Plot continuum_rheology_plot(const nlohmann::json& answer);

}  // namespace jamflow::client
