// The paper's analysis as pure functions over measured points: f_c, the pressure fit, phi_c,
// both scaling collapses, and f_c as f_50 over fresh seeds (f50_estimate).
//
// Units are the kernel's (d0 = m0 = k = 1, so f0 = k d0/m0 = 1 and Q0 = sqrt(m0 k) = 1).
// Nothing here does I/O or touches the store; every function is deterministic. Functions
// return a result whose `ok`/`state` field says when the data do not allow an answer (too few
// points, no crossing); they throw std::invalid_argument only for arguments no data could make
// sensible (a negative tolerance, H <= 0).
//
// References to the paper (docs/../shared/paper/critical-scaling-paper.tex):
// - f_c rule, section "Flow near jamming": f_c is the force at which Q exceeds
//   Q_th = 1e-4 Q0 (H/d0)^2;
// - phi_c rule, Appendix "Pressure in the jammed state": phi_c is the phi0 at which P(f = 0)
//   exceeds P_th = 1e-5 f0/d0; the fit P = B (phi0 - phi_c) is Eq. Lim:Pi;
// - f_c = 2 mu_s Pi(phi0)/(rho_s phi0 H): Eq. Eq:fc, with rho_s = 4/pi (mass m0 = 1 of a disk of
//   diameter d0 = 1, so rho_s = m0/(pi d0^2/4));
// - f_c H = F(phi0 - phi_c): Eq. Eq:scaling_fc, with F(xi) = 2 mu_s B xi/(rho_s phi_c) linear;
// - Q/(H^2 sqrt(phi0 - phi_c)) = Q(f H/(phi0 - phi_c)): Eq. Eq:scaling, with
//   Q(x) = alpha (beta x - 1)^2 near onset.
#pragma once

#include "jamflow/analysis/collapse.hpp"
#include "jamflow/analysis/continuum_fit.hpp"
#include "jamflow/analysis/continuum_model.hpp"
#include "jamflow/analysis/f50_estimate.hpp"
#include "jamflow/analysis/pressure_fit.hpp"
#include "jamflow/analysis/threshold.hpp"
