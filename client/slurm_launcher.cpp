// The sbatch pilot array (see slurm_launcher.hpp).
#include "slurm_launcher.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "api_client.hpp"

extern char** environ;

namespace jamflow::client {

namespace {

// A pilot stops taking jobs this long before its early SIGTERM, so that a job it starts has
// at least this much time before it must checkpoint and release.
constexpr long k_claim_margin_s = 60;

void require(bool ok, const std::string& message) {
  if (!ok) throw CliError(k_exit_usage, message);
}

// Single-quoted for bash.
std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

long walltime_seconds(const std::string& text) {
  static const std::regex shape(R"((?:(\d+)-)?(\d{1,2}):(\d{2}):(\d{2}))");
  std::smatch m;
  require(std::regex_match(text, m, shape), "--time must be [D-]HH:MM:SS (e.g. 02:00:00), got '" + text + "'");
  const long days = m[1].matched ? std::stol(m[1]) : 0;
  const long h = std::stol(m[2]), min = std::stol(m[3]), s = std::stol(m[4]);
  require(min < 60 && s < 60, "--time minutes and seconds must be below 60, got '" + text + "'");
  const long total = ((days * 24 + h) * 60 + min) * 60 + s;
  require(total > 0, "--time must be longer than zero");
  return total;
}

std::string pilot_job_name(const std::string& sweep_id) { return "jamflow-sweep-" + sweep_id; }

std::string pilot_script(const PilotArray& a) {
  require(!a.sweep_id.empty() && a.sweep_id.find_first_not_of("0123456789") == std::string::npos,
          "SWEEP_ID must be a positive integer, got '" + a.sweep_id + "'");
  require(a.nodes >= 1 && a.nodes <= 10000, "--nodes must be in 1..10000");
  require(a.procs_per_node >= 1 && a.procs_per_node <= 1024, "--procs-per-node must be in 1..1024");
  const long walltime = walltime_seconds(a.walltime);
  require(a.signal_seconds >= 1 && a.signal_seconds < walltime,
          "--signal-seconds must be in 1.." + std::to_string(walltime - 1) + " (below --time)");
  const long claim_until = std::max(1L, walltime - a.signal_seconds - k_claim_margin_s);
  char max_hours[32];
  std::snprintf(max_hours, sizeof max_hours, "%.6f", static_cast<double>(claim_until) / 3600.0);
  const std::string name = pilot_job_name(a.sweep_id);
  const std::string dir = std::filesystem::absolute(a.work_dir).string();

  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# jamflow pilots for sweep " << a.sweep_id << ": each array task is one jamflow-worker leasing jobs from\n"
    << "# " << a.server_url << " until nothing is left (--idle-exit). It takes no new job after --max-hours\n"
    << "# (walltime - signal - " << k_claim_margin_s << " s) and, at SIGTERM (B:TERM@" << a.signal_seconds
    << " s before walltime, or scancel),\n"
    << "# checkpoints its running jobs to the server and releases them: a walltime stop is not a failed attempt.\n"
    << "#SBATCH --job-name=" << name << "\n"
    << "#SBATCH --array=0-" << a.nodes - 1 << "\n"
    << "#SBATCH --nodes=1\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --cpus-per-task=" << a.procs_per_node << "\n"
    << "#SBATCH --time=" << a.walltime << "\n"
    << "#SBATCH --signal=B:TERM@" << a.signal_seconds << "\n"
    << "#SBATCH --output=" << dir << "/pilot-%A_%a.log\n";
  if (a.partition) s << "#SBATCH --partition=" << *a.partition << "\n";
  if (a.account) s << "#SBATCH --account=" << *a.account << "\n";
  s << "set -eu\n"
    << "# exec: the pilot is the batch shell, so sbatch's --signal reaches it.\n"
    << "exec " << quoted(a.worker) << " work --server " << quoted(a.server_url);
  if (!a.token_file.empty()) s << " --token-file " << quoted(std::filesystem::absolute(a.token_file).string());
  s << " \\\n  --data " << quoted(dir) << "/sweep-" << a.sweep_id << "-task-\"${SLURM_ARRAY_TASK_ID:-0}\""
    << " --procs " << a.procs_per_node << " --idle-exit --max-hours " << max_hours;
  if (!a.worker_options.empty()) s << " " << a.worker_options;
  s << "\n";
  return s.str();
}

ProgramOutput run_program(const std::vector<std::string>& argv) {
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) throw CliError(k_exit_failed, "cannot create a pipe");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  std::vector<std::string> storage = argv;
  std::vector<char*> args;
  for (std::string& arg : storage) args.push_back(arg.data());
  args.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  ProgramOutput result;
  if (spawned != 0) {
    ::close(pipe_fds[0]);
    throw CliError(k_exit_failed, argv[0] + " cannot be run (is SLURM's client installed and on PATH?)");
  }
  char buffer[4096];
  ssize_t n = 0;
  while ((n = ::read(pipe_fds[0], buffer, sizeof buffer)) > 0) result.out.append(buffer, static_cast<std::size_t>(n));
  ::close(pipe_fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return result;
}

int submit_pilots(const PilotArray& array, bool dry_run, std::ostream& out) {
  const std::string script = pilot_script(array);
  if (dry_run) {
    out << script;
    return k_exit_ok;
  }
  std::filesystem::create_directories(array.work_dir);
  const std::string path = (std::filesystem::path(array.work_dir) / (pilot_job_name(array.sweep_id) + ".sbatch")).string();
  {
    std::ofstream file(path);
    file << script;
    if (!file) throw CliError(k_exit_failed, "cannot write the sbatch script " + path);
  }
  const ProgramOutput submitted = run_program({"sbatch", "--parsable", path});
  if (submitted.status != 0) {
    throw CliError(k_exit_failed, "sbatch " + path + " failed with status " + std::to_string(submitted.status));
  }
  std::string job_id = submitted.out.substr(0, submitted.out.find_first_of(";\n"));
  out << "submitted pilot array " << job_id << " (" << array.nodes << " task(s), " << pilot_job_name(array.sweep_id)
      << "), script " << path << "\n";
  return k_exit_ok;
}

int pilot_status(const std::string& sweep_id, std::ostream& out) {
  const ProgramOutput queue =
      run_program({"squeue", "-h", "--name=" + pilot_job_name(sweep_id), "-o", "%i %T %M %l %R"});
  if (queue.status != 0) throw CliError(k_exit_failed, "squeue failed with status " + std::to_string(queue.status));
  out << "pilots of sweep " << sweep_id << " (squeue: job state elapsed limit reason):\n";
  out << (queue.out.empty() ? std::string("  none queued or running\n") : queue.out);
  return k_exit_ok;
}

int cancel_pilots(const std::string& sweep_id, std::ostream& out) {
  const ProgramOutput cancelled = run_program({"scancel", "--name=" + pilot_job_name(sweep_id)});
  if (cancelled.status != 0) {
    throw CliError(k_exit_failed, "scancel failed with status " + std::to_string(cancelled.status));
  }
  out << "cancelled the pilots of sweep " << sweep_id << " (SIGTERM: running jobs are checkpointed and released)\n";
  return k_exit_ok;
}

}  // namespace jamflow::client
