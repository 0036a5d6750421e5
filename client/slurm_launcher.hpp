// `jamflow slurm submit|status|cancel`: an sbatch job array of jamflow-worker pilots that lease
// one sweep's jobs over HTTP (the lease API), run locally through sbatch, squeue and scancel.
// The truth about jobs stays in the server's store; SLURM only starts and stops pilots.
#pragma once

#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace jamflow::client {

struct PilotArray {
  std::string sweep_id;
  int nodes = 1;         // array tasks, one node each; 1..10000
  std::string walltime;  // [D-]HH:MM:SS
  std::optional<std::string> partition, account;
  int procs_per_node = 1;                   // worker processes per pilot; 1..1024
  int signal_seconds = 300;                 // sbatch --signal=B:TERM@S: checkpoint and release this early
  std::string server_url;                   // what the pilots lease from (reachable from the compute nodes)
  std::string token_file;                   // read by the pilots (on a file system the compute nodes see)
  std::string worker = "jamflow-worker";    // the pilot executable on the compute nodes (default_worker())
  std::string worker_options;               // appended verbatim to the pilot's command (e.g. --checkpoint-every 600)
  std::string work_dir = "jamflow-pilots";  // sbatch script, pilot logs and result spools
};

// Seconds in [D-]HH:MM:SS; throws CliError (usage) naming --time and the allowed form.
long walltime_seconds(const std::string& text);
// Checks every field (CliError naming the flag and its range) and returns the sbatch script.
std::string pilot_script(const PilotArray& array);
// The job name every pilot of the sweep carries: jamflow-sweep-<id>.
std::string pilot_job_name(const std::string& sweep_id);

// The jamflow-worker beside this jamflow executable (the same folder, as installed, or the
// build tree's ../worker/), as an absolute path; "jamflow-worker" (looked up on PATH) when there
// is none.
std::string default_worker();
// The worker as the script names it: a path (with a '/') to an executable file, made absolute,
// or a name found as an executable on PATH. Throws CliError (usage) naming --worker otherwise:
// a pilot that cannot find its worker exits 127 at once, and the sweep never drains.
std::string resolved_worker(const std::string& worker);

// Checks the worker (resolved_worker), writes the script into work_dir and submits it with
// sbatch; prints the array's job id, and records it in work_dir for pilot_status.
int submit_pilots(PilotArray array, bool dry_run, std::ostream& out);
// squeue's view of the sweep's pilots, and every pilot of the arrays submitted from work_dir
// that is no longer queued or running: its state and exit code while SLURM still knows them
// (scontrol), and the last lines of its log.
int pilot_status(const std::string& sweep_id, const std::string& work_dir, std::ostream& out);
// scancel of every pilot of the sweep (SIGTERM first: running jobs are checkpointed and released).
int cancel_pilots(const std::string& sweep_id, std::ostream& out);

// Runs argv (argv[0] looked up on PATH) and returns its exit status and standard output.
struct ProgramOutput {
  int status = -1;
  std::string out;
};
ProgramOutput run_program(const std::vector<std::string>& argv);

}  // namespace jamflow::client
