// Extended XYZ and LAMMPS data writers.
#include "jamflow/export.hpp"

#include <cmath>
#include <iomanip>

#include "jamflow/units.hpp"

namespace jamflow {

namespace {
bool is_small(const State& state, std::size_t i) { return state.radius[i] <= 0.5 + 1e-12; }
}  // namespace

void write_extended_xyz(const State& state, std::ostream& out, double time) {
  const auto plates = static_cast<std::size_t>(std::llround(state.channel.L));
  const double half_height = state.channel.half_height();
  out << state.size() + 2 * plates << '\n';
  out << std::setprecision(17);
  out << "Lattice=\"" << state.channel.L << " 0 0 0 " << state.channel.H + 2.0 << " 0 0 0 1\" Origin=\"0 "
      << -half_height - 1.0 << " 0\" pbc=\"T F F\" Time=" << time
      << " Properties=species:S:1:pos:R:3:radius:R:1:mass:R:1:velo:R:3\n";
  for (std::size_t n = 0; n < plates; ++n) {
    for (double z : {-half_height, half_height}) {
      out << "P " << static_cast<double>(n) << ' ' << z << " 0 0.5 1 0 0 0\n";
    }
  }
  for (std::size_t i = 0; i < state.size(); ++i) {
    out << (is_small(state, i) ? "S " : "B ") << state.channel.wrap_x(state.x[i]) << ' ' << state.z[i] << " 0 "
        << state.radius[i] << ' ' << state.mass[i] << ' ' << state.vx[i] << ' ' << state.vz[i] << " 0\n";
  }
}

void write_lammps_data(const State& state, std::ostream& out) {
  const auto plates = static_cast<std::size_t>(std::llround(state.channel.L));
  const double half_height = state.channel.half_height();
  const double pi = std::acos(-1.0);
  auto density = [pi](double radius, double mass) { return mass / (4.0 / 3.0 * pi * radius * radius * radius); };
  out << std::setprecision(17);
  out << "jamflow state: x periodic, y = z between plates at +-" << half_height << "\n\n";
  out << state.size() + 2 * plates << " atoms\n3 atom types\n\n";
  out << "0 " << state.channel.L << " xlo xhi\n";
  out << -half_height - 1.5 << ' ' << half_height + 1.5 << " ylo yhi\n";
  out << "-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n";
  // atom_style sphere: id type diameter density x y z. LAMMPS derives the mass from a 3D
  // sphere's volume, so the density is chosen to give our 2D masses exactly.
  std::size_t id = 1;
  for (int side = 0; side < 2; ++side) {
    const double z = side == 0 ? half_height : -half_height;
    for (std::size_t n = 0; n < plates; ++n) {
      out << id++ << " 3 1 " << density(0.5, disk_mass(k_plate_diameter)) << ' ' << static_cast<double>(n) << ' ' << z
          << " 0\n";
    }
  }
  for (std::size_t i = 0; i < state.size(); ++i) {
    out << id++ << ' ' << (is_small(state, i) ? 1 : 2) << ' ' << 2.0 * state.radius[i] << ' '
        << density(state.radius[i], state.mass[i]) << ' ' << state.channel.wrap_x(state.x[i]) << ' ' << state.z[i]
        << " 0\n";
  }
  out << "\nVelocities\n\n";
  id = 1;
  for (std::size_t n = 0; n < 2 * plates; ++n) out << id++ << " 0 0 0 0 0 0\n";
  for (std::size_t i = 0; i < state.size(); ++i)
    out << id++ << ' ' << state.vx[i] << ' ' << state.vz[i] << " 0 0 0 0\n";
}

}  // namespace jamflow
