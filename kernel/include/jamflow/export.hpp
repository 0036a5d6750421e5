// Writing a state for other tools: extended XYZ (OVITO) and a LAMMPS data file.
#pragma once

#include <ostream>

#include "jamflow/state.hpp"

namespace jamflow {

// Extended XYZ with the plate disks included (species P), mobile disks as S (small) and B
// (big); columns: species, position (x, z mapped to the file's x, y), radius, mass, velocity.
void write_extended_xyz(const State& state, std::ostream& out, double time = 0.0);

// A LAMMPS data file (atom_style sphere, 2d, x-y plane = our x-z): types 1 and 2 are the small
// and big mobile disks, type 3 the plate disks at (n, +-H/2); velocities included. Plates are
// ids 1..2L, mobile disks follow in index order.
void write_lammps_data(const State& state, std::ostream& out);

}  // namespace jamflow
