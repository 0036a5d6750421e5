// Bench-only driver for bench/accuracy: runs one scene through the kernel API with knobs the
// scene document does not offer (the Verlet skin, dt beyond the validator's bound), and
// measures the two-disk restitution coefficient at a given dt.
//
// Usage:
//   accuracy_driver run SCENE_JSON [--skin S] [--dt DT]
//       SCENE_JSON is a scene document (text); it is validated by parse_scene, then --dt and
//       --skin are set on the Scene struct without validation. Prints one JSON line: the
//       result's scalars, its cost and the knobs used.
//   accuracy_driver restitution DT [ETA]
//       Head-on collisions of two small disks (the stiffest pair) at DT, averaged over eight
//       phases of the contact start; prints the mean e, the analytic e and the mean relative error.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "jamflow/integrator.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/units.hpp"

namespace {

using namespace jamflow;

// Analytic restitution of a linear spring-dashpot (Schwager & Poeschel, Phys. Rev. E 78,
// 051304 (2008)): e = exp(-pi beta / sqrt(omega0^2 - beta^2)), omega0^2 = k / m_eff,
// beta = eta / (2 m_eff).
double analytic_restitution(double d1, double d2, double eta) {
  const double m1 = disk_mass(d1), m2 = disk_mass(d2);
  const double m_eff = m1 * m2 / (m1 + m2);
  const double beta = eta / (2.0 * m_eff);
  return std::exp(-std::numbers::pi * beta / std::sqrt(1.0 / m_eff - beta * beta));
}

// One head-on collision at closing speed 0.1; returns -v_rel(after) / v_rel(before), or NaN
// when the pair never separates (the step is too coarse to resolve the contact).
double simulated_restitution(double d1, double d2, double eta, double dt, double offset) {
  State state;
  state.channel = Channel{50.0, 50.0};
  state.resize(2);
  const double contact = 0.5 * (d1 + d2);
  const double diameters[2] = {d1, d2};
  const double xs[2] = {25.0 - 0.5 * contact - offset, 25.0 + 0.5 * contact + offset};
  const double vs[2] = {0.05, -0.05};
  for (int i = 0; i < 2; ++i) {
    state.radius[i] = 0.5 * diameters[i];
    state.mass[i] = disk_mass(diameters[i]);
    state.inv_mass[i] = 1.0 / state.mass[i];
    state.x[i] = xs[i];
    state.vx[i] = vs[i];
  }
  VerletList list(0.3);
  list.rebuild(state);
  const LinearSpringDashpot law{1.0, eta};
  compute_forces(state, list, law, 0.0);
  bool touched = false;
  for (int step = 0; step < 1000000; ++step) {
    velocity_verlet_step(state, list, law, 0.0, dt);
    const double gap = std::abs(state.x[1] - state.x[0]) - contact;
    if (!std::isfinite(gap)) return std::nan("");
    if (gap < 0) touched = true;
    if (touched && gap > 0.01) return -(state.vx[0] - state.vx[1]) / 0.1;
  }
  return std::nan("");
}

int restitution_command(double dt, double eta) {
  const double exact = analytic_restitution(1.0, 1.0, eta);
  double sum = 0.0, error_sum = 0.0;
  constexpr int k_phases = 8;
  for (int phase = 0; phase < k_phases; ++phase) {
    const double offset = 0.01 + phase * dt * 0.1 / k_phases / 2.0;
    const double e = simulated_restitution(1.0, 1.0, eta, dt, offset);
    sum += e;
    error_sum += std::abs(e - exact) / exact;
  }
  const nlohmann::json out = {
      {"dt", dt},
      {"eta", eta},
      {"restitution", std::isfinite(sum) ? nlohmann::json(sum / k_phases) : nlohmann::json(nullptr)},
      {"analytic", exact},
      {"relative_error", std::isfinite(error_sum) ? nlohmann::json(error_sum / k_phases) : nlohmann::json(nullptr)}};
  std::cout << out.dump() << "\n";
  return 0;
}

int run_command(int argc, char** argv) {
  Scene scene = parse_scene_text(argv[2]);
  for (int a = 3; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const double value = std::strtod(argv[a + 1], nullptr);
    if (flag == "--skin") {
      scene.neighbor_skin = value;
    } else if (flag == "--dt") {
      scene.dt = value;
    } else {
      std::cerr << "error: unknown option " << flag << "\n";
      return 2;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  Simulation simulation(scene);
  simulation.run();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const nlohmann::json r = simulation.result();
  nlohmann::json out;
  for (const char* key : {"status", "stop_reason", "N", "Q", "Q_err", "plate_pressure", "plate_pressure_err",
                          "virial_pressure", "force_balance", "steps", "production_time", "particle_steps"}) {
    out[key] = r.at(key);
  }
  if (r.contains("reason")) out["reason"] = r.at("reason");
  out["wall_seconds"] = wall;
  out["dt"] = scene.dt;
  out["skin"] = scene.neighbor_skin;
  // The steady test's tolerance; null for a rule that does not judge the window (fixed, static).
  const WindowTolerances* tolerances = scene.stop->window_tolerances();
  out["rel_tol"] = tolerances != nullptr ? nlohmann::json(tolerances->rel_tol) : nlohmann::json(nullptr);
  out["prep_time"] = scene.prep_time;
  std::cout << out.dump() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string verb = argc > 1 ? argv[1] : "";
    if (verb == "run" && argc >= 3) return run_command(argc, argv);
    if (verb == "restitution" && argc >= 3) {
      return restitution_command(std::strtod(argv[2], nullptr), argc > 3 ? std::strtod(argv[3], nullptr) : 1.0);
    }
    std::cerr << "usage: accuracy_driver run SCENE_JSON [--skin S] [--dt DT] | restitution DT [ETA]\n";
    return 2;
  } catch (const SceneError& error) {
    std::cerr << "error: invalid scene, field " << error.field() << ": " << error.what() << "\n";
    return 2;
  } catch (const std::exception& error) {
    std::cerr << "error: " << error.what() << "\n";
    return 1;
  }
}
