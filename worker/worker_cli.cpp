// Argument parsing for jamflow-worker (CLI11).
#include "worker_cli.hpp"

#include <CLI/CLI.hpp>
#include <iostream>
#include <stdexcept>

#include "jamflow/kernel_path.hpp"
#include "jamflow/provenance.hpp"
#include "run_command.hpp"
#include "work_command.hpp"

namespace jamflow::worker {

int run(int argc, char** argv) {
  CLI::App app{"jamflow-worker: runs granular-flow scenes (standalone, or from the job queue)"};
  app.set_version_flag("--version", std::string(version_string()));
  app.require_subcommand(1);

  RunOptions run_options;
  CLI::App* run_verb = app.add_subcommand("run", "simulate one scene standalone and print its result JSON");
  run_verb->add_option("scene", run_options.scene_path, "scene JSON file (schema/scene.schema.json)")->required();
  run_verb->add_option("--out", run_options.out_path, "write the result JSON here instead of stdout");
  run_verb->add_option("--checkpoint", run_options.checkpoint_path,
                       "checkpoint file: resumed from when it exists, written periodically and on SIGTERM/SIGINT");
  run_verb->add_option("--checkpoint-every", run_options.checkpoint_every_s, "seconds of wall time between checkpoints")
      ->check(CLI::PositiveNumber);
  run_verb->add_option("--snapshot", run_options.snapshot_path, "write the final state as extended XYZ");

  ExportOptions export_options;
  CLI::App* export_verb = app.add_subcommand("export", "write a state as extended XYZ and/or a LAMMPS data file");
  export_verb->add_option("scene", export_options.scene_path, "scene JSON file")->required();
  export_verb->add_option("--checkpoint", export_options.checkpoint_path, "export the state saved in this checkpoint");
  export_verb->add_option("--stage", export_options.stage, "without --checkpoint: run up to this stage first")
      ->check(CLI::IsMember({"placed", "relaxed", "prepared"}));
  export_verb->add_option("--xyz", export_options.xyz_path, "extended XYZ output (OVITO)");
  export_verb->add_option("--lammps-data", export_options.lammps_data_path, "LAMMPS data file output");

  add_work_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? k_exit_ok : k_exit_invalid;
  }
  // JAMFLOW_KERNEL_PATH is read when the first step runs; a bad value is refused here, before
  // any job is claimed or any file written, instead of aborting the run that reads it.
  try {
    (void)kernel_path();
  } catch (const std::invalid_argument& error) {
    std::cerr << "jamflow-worker: " << error.what() << "\n";
    return k_exit_invalid;
  }
  if (run_verb->parsed()) return run_scene_command(run_options);
  if (export_verb->parsed()) return export_command(export_options);
  return run_work_command_if_parsed(app);
}

}  // namespace jamflow::worker
