// Quantiles of Student's t distribution.
#include "jamflow/analysis/student_t.hpp"

namespace jamflow::analysis {

double t_quantile_95(int dof) {
  static constexpr double k_table[] = {1.960, 12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228};
  if (dof <= 0) return k_table[0];
  if (dof <= 10) return k_table[dof];
  return 1.960 + 2.4 / static_cast<double>(dof);
}

}  // namespace jamflow::analysis
