// The standalone run and the state export.
#include "run_command.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "jamflow/checkpoint.hpp"
#include "jamflow/common/file_io.hpp"
#include "jamflow/export.hpp"
#include "jamflow/simulation.hpp"
#include "output_target.hpp"
#include "progress_line.hpp"
#include "shutdown_signal.hpp"
#include "worker_cli.hpp"

namespace jamflow::worker {

namespace {

// Loads and validates the scene, printing the refusal; nullopt on an invalid scene.
std::optional<Scene> load_scene(const std::string& path) {
  try {
    return parse_scene_text(common::read_file(path));
  } catch (const SceneError& error) {
    std::fprintf(stderr, "error: invalid scene%s%s: %s\n", error.field().empty() ? "" : ", field ",
                 error.field().c_str(), error.what());
  } catch (const std::runtime_error& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
  }
  return std::nullopt;
}

// The checkpoint file's bytes; an unreadable one is refused like a damaged one (CheckpointError).
std::vector<unsigned char> read_checkpoint_file(const std::string& path) {
  try {
    return common::read_file_bytes(path);
  } catch (const common::FileError& error) {
    throw CheckpointError(error.what());
  }
}

}  // namespace

int run_scene_command(const RunOptions& options) {
  const std::optional<Scene> scene = load_scene(options.scene_path);
  if (!scene) return k_exit_invalid;
  // Output paths are judged before the run, so a refusal costs nothing.
  std::optional<OutputTarget> out_target, snapshot_target;
  try {
    if (!options.out_path.empty()) out_target = resolve_output_target("--out", options.out_path);
    if (!options.snapshot_path.empty()) snapshot_target = resolve_output_target("--snapshot", options.snapshot_path);
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_invalid;
  }
  for (const auto* target : {&out_target, &snapshot_target}) {
    if (*target && (*target)->notice) std::fprintf(stderr, "%s\n", (*target)->notice->c_str());
  }
  install_shutdown_handlers();

  std::optional<Simulation> simulation;
  if (!options.checkpoint_path.empty() && std::filesystem::exists(options.checkpoint_path)) {
    try {
      simulation.emplace(Simulation::restore(*scene, read_checkpoint_file(options.checkpoint_path)));
      std::fprintf(stderr, "resumed from checkpoint '%s' at step %lld\n", options.checkpoint_path.c_str(),
                   static_cast<long long>(simulation->progress().steps));
    } catch (const CheckpointError& error) {
      std::fprintf(stderr, "error: refusing checkpoint '%s': %s (delete it to start over)\n",
                   options.checkpoint_path.c_str(), error.what());
      return k_exit_checkpoint;
    }
  } else {
    simulation.emplace(*scene);
  }

  ProgressLine progress_line(stderr);
  auto last_checkpoint = std::chrono::steady_clock::now();
  auto save_checkpoint = [&]() {
    if (options.checkpoint_path.empty()) return;
    common::write_file_atomically(options.checkpoint_path, simulation->checkpoint());
    last_checkpoint = std::chrono::steady_clock::now();
  };
  try {
    const bool finished = simulation->run([&](const Progress& progress) {
      progress_line.update(progress);
      if (shutdown_requested()) return false;
      const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count();
      if (!options.checkpoint_path.empty() && since >= options.checkpoint_every_s) save_checkpoint();
      return true;
    });
    progress_line.finish();
    if (!finished) {
      save_checkpoint();
      std::fprintf(stderr, "interrupted by signal %d%s\n", shutdown_signal(),
                   options.checkpoint_path.empty() ? " (no --checkpoint given: progress is lost)"
                                                   : ", checkpoint written; run again to resume");
      return k_exit_interrupted;
    }
    const nlohmann::json result = simulation->result();
    const std::string text = result.dump(2) + "\n";
    if (options.out_path.empty()) {
      std::fwrite(text.data(), 1, text.size(), stdout);
    } else {
      common::write_file_atomically(out_target->path, text);
    }
    if (!options.snapshot_path.empty()) {
      std::ostringstream xyz;
      write_extended_xyz(simulation->state(), xyz, result.value("sim_time", 0.0));
      common::write_file_atomically(snapshot_target->path, xyz.str());
    }
    if (result.at("status") == "unstable") {
      std::fprintf(stderr, "unstable: %s\n", result.value("reason", std::string()).c_str());
      return k_exit_unstable;
    }
    return k_exit_ok;
  } catch (const std::exception& error) {
    progress_line.finish();
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_failure;
  }
}

int export_command(const ExportOptions& options) {
  const std::optional<Scene> scene = load_scene(options.scene_path);
  if (!scene) return k_exit_invalid;
  if (options.xyz_path.empty() && options.lammps_data_path.empty()) {
    std::fprintf(stderr, "error: give --xyz FILE and/or --lammps-data FILE\n");
    return k_exit_invalid;
  }
  try {
    std::optional<Simulation> simulation;
    if (!options.checkpoint_path.empty()) {
      simulation.emplace(Simulation::restore(*scene, read_checkpoint_file(options.checkpoint_path)));
    } else {
      simulation.emplace(*scene);
      if (options.stage != "placed") {
        const Phase stop_before = options.stage == "relaxed" ? Phase::prepare : Phase::produce;
        simulation->run(
            [&](const Progress& progress) { return static_cast<int>(progress.phase) < static_cast<int>(stop_before); });
      }
    }
    if (!options.xyz_path.empty()) {
      std::ostringstream xyz;
      write_extended_xyz(simulation->state(), xyz, simulation->progress().phase_time);
      common::write_file_atomically(options.xyz_path, xyz.str());
    }
    if (!options.lammps_data_path.empty()) {
      std::ostringstream data;
      write_lammps_data(simulation->state(), data);
      common::write_file_atomically(options.lammps_data_path, data.str());
    }
    return k_exit_ok;
  } catch (const CheckpointError& error) {
    std::fprintf(stderr, "error: refusing checkpoint '%s': %s\n", options.checkpoint_path.c_str(), error.what());
    return k_exit_checkpoint;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_failure;
  }
}

}  // namespace jamflow::worker
