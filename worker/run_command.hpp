// `jamflow-worker run` and `export`: one scene standalone, without server or queue.
#pragma once

#include <string>

namespace jamflow::worker {

struct RunOptions {
  std::string scene_path;
  std::string out_path;         // result JSON; stdout when empty
  std::string checkpoint_path;  // resume from it when present; written periodically and on SIGTERM
  std::string snapshot_path;    // final state as extended XYZ
  double checkpoint_every_s = 300.0;
};
int run_scene_command(const RunOptions& options);

struct ExportOptions {
  std::string scene_path;
  std::string checkpoint_path;    // state to export; else the scene is run up to `stage`
  std::string stage = "relaxed";  // placed | relaxed | prepared
  std::string xyz_path;
  std::string lammps_data_path;
};
int export_command(const ExportOptions& options);

}  // namespace jamflow::worker
