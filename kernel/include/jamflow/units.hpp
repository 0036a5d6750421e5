// Units and material constants shared by the whole kernel.
//
// Units everywhere: d0 = m0 = k = 1 (the small diameter, the small disk's mass and the
// spring constant), so time is in sqrt(m0/k), force in k d0, velocity in d0 sqrt(k/m0), mass
// flux Q in sqrt(m0 k) (the paper's v0, f0 and Q0).
#pragma once

#include <numbers>

namespace jamflow {

// Mass per area: a disk of diameter d0 has mass m0, so rho_s = m0 / (pi d0^2 / 4) = 4/pi.
inline constexpr double k_rho_s = 4.0 / std::numbers::pi;
// Diameter of every plate disk.
inline constexpr double k_plate_diameter = 1.0;

// Mass of a disk of diameter d: proportional to its area (paper, section Setup).
constexpr double disk_mass(double diameter) { return diameter * diameter; }

}  // namespace jamflow
