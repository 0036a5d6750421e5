// Quantiles of Student's t distribution for the intervals of the least-squares fits.
// Part of jamflow_analysis (see analysis.hpp).
#pragma once

namespace jamflow::analysis {

// Two-sided 95 % quantile of Student's t with `dof` degrees of freedom (t_{0.975, dof}): the
// tabulated values for 1-10, 1.960 + 2.4/dof beyond (within 0.01 of the exact quantile), and
// the normal 1.960 for dof <= 0 (a fit whose errors are taken as known).
double t_quantile_95(int dof);

}  // namespace jamflow::analysis
