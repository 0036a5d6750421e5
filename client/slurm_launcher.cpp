// The sbatch pilot array (see slurm_launcher.hpp).
#include "slurm_launcher.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "api_client.hpp"

namespace jamflow::client {

namespace {

// A pilot stops taking jobs this long before its early SIGTERM, so that a job it starts has
// at least this much time before it must checkpoint and release.
constexpr long k_claim_margin_s = 60;

void require(bool ok, const std::string& message) {
  if (!ok) throw CliError(k_exit_usage, message);
}

// The value as an error message can show it: control characters as \xNN.
std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\x%02x", c);
      out += escaped;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

// Every value the batch script carries is checked here: a newline (or any control character)
// would end its line, and whatever followed would run as a line of the script of its own.
void refuse_control_characters(const std::string& option, const std::string& value) {
  for (unsigned char c : value) {
    require(!(c < 0x20 || c == 0x7f),
            option + " must not contain control characters (newline, tab, ...); got '" + printable(value) + "'");
  }
}

// An #SBATCH argument: sbatch reads it up to a blank or an unquoted '#', takes "..." as one
// argument and a backslash as an escape, so the value goes in double quotes with '"' and '\'
// escaped.
std::string sbatch_quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Single-quoted for bash.
std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The arrays submitted for a sweep from this folder, one job id a line (read by pilot_status).
std::string arrays_file(const std::string& work_dir, const std::string& sweep_id) {
  return (std::filesystem::path(work_dir) / (pilot_job_name(sweep_id) + ".arrays")).string();
}

constexpr std::size_t k_log_tail_lines = 5;

std::vector<std::string> last_lines(const std::filesystem::path& file, std::size_t count) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    lines.push_back(printable(line));
    if (lines.size() > count) lines.erase(lines.begin());
  }
  return lines;
}

// "JobState=FAILED ExitCode=127:0" of an ended task while slurmctld remembers it (MinJobAge);
// without accounting (sacct) nothing else knows it afterwards.
std::string ended_state(const std::string& job) {
  const ProgramOutput shown = run_program({"scontrol", "-o", "show", "job", job});
  std::string state, exit_code;
  static const std::regex state_field(R"(JobState=(\S+))"), exit_field(R"( ExitCode=(\S+))");
  std::smatch m;
  if (shown.status == 0 && std::regex_search(shown.out, m, state_field)) state = m[1];
  if (shown.status == 0 && std::regex_search(shown.out, m, exit_field)) exit_code = m[1];
  if (state.empty()) return "ended (SLURM no longer remembers its state)";
  return state + (exit_code.empty() ? "" : " exit " + exit_code);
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
  refuse_control_characters("--server (or JAMFLOW_SERVER)", a.server_url);
  refuse_control_characters("--token-file (or JAMFLOW_TOKEN_FILE)", a.token_file);
  refuse_control_characters("--dir", a.work_dir);
  refuse_control_characters("--worker", a.worker);
  refuse_control_characters("--worker-options", a.worker_options);
  if (a.partition) refuse_control_characters("--partition", *a.partition);
  if (a.account) refuse_control_characters("--account", *a.account);
  const long claim_until = std::max(1L, walltime - a.signal_seconds - k_claim_margin_s);
  char max_hours[32];
  std::snprintf(max_hours, sizeof max_hours, "%.6f", static_cast<double>(claim_until) / 3600.0);
  const std::string name = pilot_job_name(a.sweep_id);
  const std::string dir = std::filesystem::absolute(a.work_dir).string();
  // --output's value is a file name pattern: a '%' of the folder's own is written "%%".
  std::string output_pattern;
  for (char c : dir) output_pattern += c == '%' ? std::string("%%") : std::string(1, c);
  output_pattern += "/pilot-%A_%a.log";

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
    << "#SBATCH --output=" << sbatch_quoted(output_pattern) << "\n";
  if (a.partition) s << "#SBATCH --partition=" << sbatch_quoted(*a.partition) << "\n";
  if (a.account) s << "#SBATCH --account=" << sbatch_quoted(*a.account) << "\n";
  s << "set -eu\n"
    << "# A pilot that cannot start its worker says so in its log (jamflow slurm status shows it).\n"
    << "command -v " << quoted(a.worker) << " > /dev/null || { echo \"jamflow pilot on $(hostname): cannot run \""
    << quoted(a.worker) << "\" (not found or not executable)\" >&2; exit 127; }\n"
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
  args.reserve(storage.size() + 1);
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

std::string default_worker() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path folder = self.parent_path();
    for (const auto& candidate : {folder / "jamflow-worker", folder / ".." / "worker" / "jamflow-worker"}) {
      if (std::filesystem::is_regular_file(candidate, ec) && ::access(candidate.c_str(), X_OK) == 0) {
        return std::filesystem::weakly_canonical(candidate, ec).string();
      }
    }
  }
  return "jamflow-worker";
}

std::string resolved_worker(const std::string& worker) {
  refuse_control_characters("--worker", worker);
  require(!worker.empty(), "--worker must name jamflow-worker (a path, or a name on PATH), got ''");
  auto executable = [](const std::filesystem::path& path) {
    std::error_code ec;
    return std::filesystem::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
  };
  if (worker.find('/') != std::string::npos) {
    const std::filesystem::path path = std::filesystem::absolute(worker);
    require(executable(path), "--worker " + worker +
                                  " is not an executable file; give the path of jamflow-worker "
                                  "as the compute nodes see it (a build tree's is build/worker/jamflow-worker)");
    return path.string();
  }
  const char* path_env = std::getenv("PATH");
  const std::string path = path_env ? path_env : "";
  for (std::size_t start = 0; start <= path.size();) {
    const std::size_t colon = std::min(path.find(':', start), path.size());
    const std::string folder = path.substr(start, colon - start);
    if (!folder.empty() && executable(std::filesystem::path(folder) / worker)) return worker;
    start = colon + 1;
  }
  throw CliError(k_exit_usage, "--worker " + worker + " is not found on PATH (" + path +
                                   "): every pilot would exit 127 at once; give --worker the path of jamflow-worker "
                                   "as the compute nodes see it (a build tree's is build/worker/jamflow-worker)");
}

int submit_pilots(PilotArray array, bool dry_run, std::ostream& out) {
  array.worker = resolved_worker(array.worker);
  const std::string script = pilot_script(array);
  if (dry_run) {
    out << script;
    return k_exit_ok;
  }
  std::filesystem::create_directories(array.work_dir);
  const std::string path =
      (std::filesystem::path(array.work_dir) / (pilot_job_name(array.sweep_id) + ".sbatch")).string();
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
  {
    std::ofstream arrays(arrays_file(array.work_dir, array.sweep_id), std::ios::app);
    arrays << job_id << "\n";
  }
  out << "submitted pilot array " << job_id << " (" << array.nodes << " task(s), " << pilot_job_name(array.sweep_id)
      << "), script " << path << "\n";
  return k_exit_ok;
}

int pilot_status(const std::string& sweep_id, const std::string& work_dir, std::ostream& out) {
  const ProgramOutput queue =
      run_program({"squeue", "-h", "--name=" + pilot_job_name(sweep_id), "-o", "%i %T %M %l %R"});
  if (queue.status != 0) throw CliError(k_exit_failed, "squeue failed with status " + std::to_string(queue.status));
  out << "pilots of sweep " << sweep_id << " (squeue: job state elapsed limit reason):\n";
  out << (queue.out.empty() ? std::string("  none queued or running\n") : queue.out);
  std::set<std::string> live;  // "<array>_<task>" of the tasks squeue lists
  {
    std::istringstream lines(queue.out);
    std::string line;
    while (std::getline(lines, line)) live.insert(line.substr(0, line.find(' ')));
  }
  // Pilots that ended: a task with a log that squeue no longer lists.
  std::ifstream arrays(arrays_file(work_dir, sweep_id));
  std::string array_id;
  bool heading = false;
  while (std::getline(arrays, array_id)) {
    if (array_id.empty() || array_id.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::regex log_name("pilot-" + array_id + "_(\\d+)\\.log");
    std::vector<std::pair<int, std::filesystem::path>> logs;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(work_dir, ec)) {
      std::smatch m;
      const std::string name = entry.path().filename().string();
      if (std::regex_match(name, m, log_name)) logs.emplace_back(std::stoi(m[1]), entry.path());
    }
    std::sort(logs.begin(), logs.end());
    for (const auto& [task, log] : logs) {
      const std::string job = array_id + "_" + std::to_string(task);
      if (live.contains(job)) continue;
      if (!heading) {
        out << "pilots that ended (state and exit code while SLURM remembers them; the last lines of the log):\n";
        heading = true;
      }
      out << "  " << job << " " << ended_state(job) << " log " << log.string() << "\n";
      for (const std::string& line : last_lines(log, k_log_tail_lines)) out << "    | " << line << "\n";
    }
  }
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
