// Bench states: a LAMMPS data file reader, and the preparation of a flowing phi0 = 0.85 state.
#pragma once

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "jamflow/fire.hpp"
#include "jamflow/integrator.hpp"
#include "jamflow/observables.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/units.hpp"

namespace jamflow::bench {

inline constexpr double k_dt = 0.05;
inline constexpr double k_skin = 0.3;

struct Loaded {
  State state;
  std::vector<long> ids;  // LAMMPS id of each mobile disk, in state order
};

// Reads atom_style sphere data as written by jamflow::write_lammps_data (types 1, 2 mobile;
// type 3 plate disks, which the kernel places itself at integer x, z = +-H/2).
inline Loaded read_lammps_data(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::string line;
  double xlo = 0, xhi = 0, plate_z = 0;
  struct Atom {
    int type;
    double diameter, density, x, y, vx = 0, vy = 0;
  };
  std::map<long, Atom> atoms;
  std::string section;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    if (line.find("xlo xhi") != std::string::npos) {
      words >> xlo >> xhi;
      continue;
    }
    if (line.rfind("Atoms", 0) == 0) {
      section = "atoms";
      continue;
    }
    if (line.rfind("Velocities", 0) == 0) {
      section = "velocities";
      continue;
    }
    long id;
    if (section.empty() || !(words >> id)) continue;
    if (section == "atoms") {
      Atom atom{};
      double z;
      words >> atom.type >> atom.diameter >> atom.density >> atom.x >> atom.y >> z;
      atoms[id] = atom;
      if (atom.type == 3) plate_z = std::max(plate_z, std::abs(atom.y));
    } else {
      Atom& atom = atoms.at(id);
      words >> atom.vx >> atom.vy;
    }
  }
  Loaded loaded;
  State& state = loaded.state;
  state.channel = Channel{xhi - xlo, 2.0 * plate_z};
  std::size_t mobile = 0;
  for (const auto& [id, atom] : atoms) mobile += atom.type != 3;
  state.resize(mobile);
  std::size_t i = 0;
  const double pi = std::acos(-1.0);
  for (const auto& [id, atom] : atoms) {
    if (atom.type == 3) continue;
    const double radius = 0.5 * atom.diameter;
    state.radius[i] = radius;
    state.mass[i] = disk_mass(atom.diameter);
    const double lammps_mass = atom.density * 4.0 / 3.0 * pi * radius * radius * radius;
    if (std::abs(lammps_mass - state.mass[i]) > 1e-12 * state.mass[i]) {
      throw std::runtime_error("atom " + std::to_string(id) + ": LAMMPS mass " + std::to_string(lammps_mass) +
                               " is not d^2");
    }
    state.inv_mass[i] = 1.0 / state.mass[i];
    state.x[i] = atom.x;
    state.z[i] = atom.y;
    state.vx[i] = atom.vx;
    state.vz[i] = atom.vy;
    loaded.ids.push_back(id);
    ++i;
  }
  return loaded;
}

// A flowing phi0 = 0.85 state of an L x H channel: the scene's seeded placement, FIRE to
// |F_i| < 1e-4 (looser than the worker's 1e-9, which takes many minutes at 200 x 400), then
// `time` of flow at body_force.
inline State prepare_flowing_state(int L, double H, double body_force, double time) {
  const Scene scene = parse_scene({{"phi0", 0.85}, {"L", L}, {"H", H}, {"f", body_force}});
  State state = random_placement(scene);
  VerletList list(k_skin);
  list.set_threads(2);
  list.rebuild(state);
  compute_forces(state, list, LinearSpringDashpot{1.0, 0.0}, 0.0);
  FireParameters parameters{.dt_start = k_dt, .dt_max = 5.0 * k_dt};
  parameters.force_tolerance = 1e-4;
  FireState fire{.dt = k_dt, .alpha = parameters.alpha_start};
  fire_relax(state, list, LinearSpringDashpot{1.0, 0.0}, parameters, fire, 50000);
  // Relaxing the random placement's large overlaps can squeeze a disk through a plate (the
  // worker grows the disks in stages to avoid it); put any such disk back inside and relax again.
  int escaped = 0;
  for (std::size_t i = 0; i < state.size(); ++i) {
    const double inside = state.channel.half_height() - 0.5 * k_plate_diameter - state.radius[i];
    if (std::abs(state.z[i]) > inside) {
      state.z[i] = std::copysign(inside, state.z[i]);
      state.vx[i] = state.vz[i] = 0.0;
      ++escaped;
    }
  }
  if (escaped > 0) {
    list.rebuild(state);
    compute_forces(state, list, LinearSpringDashpot{1.0, 0.0}, 0.0);
    fire = FireState{.dt = k_dt, .alpha = parameters.alpha_start};
    fire_relax(state, list, LinearSpringDashpot{1.0, 0.0}, parameters, fire, 50000);
  }
  const LinearSpringDashpot law{1.0, scene.eta};
  compute_forces(state, list, law, body_force);
  const long steps = std::lround(time / k_dt);
  for (long step = 0; step < steps; ++step) velocity_verlet_step(state, list, law, body_force, k_dt);
  std::fprintf(stderr,
               "prepared %zu disks: FIRE %lld iterations (max |F| %.2g, %d disks put back inside), %ld steps at f = "
               "%g, Q = %.6g\n",
               state.size(), static_cast<long long>(fire.iterations), fire.max_force, escaped, steps, body_force,
               mass_flux(state));
  return state;
}

}  // namespace jamflow::bench
