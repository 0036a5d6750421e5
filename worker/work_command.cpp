// `jamflow-worker work`: a supervisor forks N worker processes that serve the SQLite job queue.
//
// Each worker process opens its own store connection, registers in the workers table, and loops:
// claim one job, run it with heartbeats well inside the lease, checkpoint it atomically into the
// data directory (DIR/<job hash>.ckpt) every --checkpoint-every seconds and on SIGTERM/SIGINT,
// then complete, fail or release it. The supervisor restarts a worker process that crashed and
// forwards SIGTERM/SIGINT to the workers.
//
// Shared preparation: a job without a checkpoint of its own starts from its family's prepared
// state DIR/prepared-<family hash>.ckpt. The first worker to need a missing one takes the
// family's preparation lock in the store (JobStore::claim_preparation), runs
// Simulation::run_until_prepared() and publishes the checkpoint; the others wait for it,
// heartbeating their own job meanwhile, and take the lock over if its holder's lock expires.
#include "work_command.hpp"

#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/checkpoint.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/store/job_store.hpp"
#include "shutdown_signal.hpp"
#include "worker_cli.hpp"

namespace jamflow::worker {

namespace {

using Clock = std::chrono::steady_clock;
using store::HeartbeatVerdict;
using store::JobStore;
using store::Lease;
using store::PreparationClaim;
using store::WriteOutcome;

struct WorkOptions {
  std::string db_path;
  std::string data_dir;
  int procs = 0;  // 0: the number of cores
  int threads = 1;
  bool idle_exit = false;
  double max_hours = 0.0;  // 0: no walltime
  double lease_seconds = 60.0;
  double checkpoint_every_s = 300.0;
  double poll_seconds = 1.0;
};

WorkOptions g_options;
CLI::App* g_verb = nullptr;
// When the supervisor started: --max-hours counts from here, also in restarted worker processes.
std::chrono::steady_clock::time_point g_started;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// One log line, written with a single write(2) so lines of concurrent processes never mix.
void log_line(const char* format, ...) __attribute__((format(printf, 1, 2)));
void log_line(const char* format, ...) {
  char line[1024];
  std::va_list args;
  va_start(args, format);
  const int length = std::vsnprintf(line, sizeof line - 1, format, args);
  va_end(args);
  std::size_t size = length < 0 ? 0 : std::min<std::size_t>(static_cast<std::size_t>(length), sizeof line - 2);
  line[size++] = '\n';
  [[maybe_unused]] const ssize_t written = ::write(STDERR_FILENO, line, size);
}

// Sleeps up to `seconds`, waking early on SIGTERM/SIGINT.
void sleep_interruptibly(double seconds) {
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  while (!shutdown_requested() && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

std::string host_name() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "unknown";
  return name;
}

nlohmann::json progress_json(const Progress& p) {
  return {{"phase", phase_name(p.phase)},
          {"phase_time", p.phase_time},
          {"production_time", p.production_time},
          {"steps", p.steps},
          {"particle_steps", p.particle_steps},
          {"Q_estimate", p.Q_estimate},
          {"particle_steps_per_s", p.particle_steps_per_s}};
}

// Why a run stopped before its end.
enum class Interruption { none, shutdown, lease_lost, cancelled };

// Runs one claimed job to its end, or until shutdown, a lost lease or a cancellation.
class JobRunner {
 public:
  JobRunner(JobStore& store, std::int64_t worker_id, const WorkOptions& options, Lease lease)
      : m_store(store), m_worker_id(worker_id), m_options(options), m_lease(std::move(lease)) {
    m_scene = parse_scene_text(m_lease.scene_json);
    m_scene.threads = m_options.threads;
    m_checkpoint_path = (std::filesystem::path(m_options.data_dir) / (m_lease.hash + ".ckpt")).string();
    m_prepared_path =
        (std::filesystem::path(m_options.data_dir) / ("prepared-" + m_lease.family_hash + ".ckpt")).string();
  }

  void run() {
    log_line("[worker %lld] claim job %lld hash %s attempt %d: phi0=%g H=%g L=%d f=%g N=%lld", worker(),
             job(), m_lease.hash.c_str(), m_lease.attempt, m_scene.phi0, m_scene.H, m_scene.L, m_scene.f,
             static_cast<long long>(particle_count(m_scene)));
    m_last_heartbeat = Clock::now();
    m_last_checkpoint = Clock::now();
    std::optional<Simulation> simulation = resume_from_checkpoint();
    const bool resumed = simulation.has_value();
    if (!simulation) simulation = start_from_prepared();
    if (simulation && !simulation->done() && m_interruption == Interruption::none) {
      m_current = &*simulation;
      if (resumed && simulation->progress().phase != Phase::produce && !simulation->prepared()) {
        publish_preparation_if_missing(*simulation);
      }
      if (m_interruption == Interruption::none && !simulation->done()) simulation->run(hook());
      m_current = nullptr;
    }
    finish(simulation);
  }

 private:
  long long worker() const { return static_cast<long long>(m_worker_id); }
  long long job() const { return static_cast<long long>(m_lease.job_id); }

  ProgressHook hook() {
    return [this](const Progress& progress) { return tick(progress); };
  }

  // Called about once per unit of simulated time: heartbeats, checkpoints, stop requests.
  bool tick(const Progress& progress) {
    if (shutdown_requested()) {
      m_interruption = Interruption::shutdown;
      return false;
    }
    if (seconds_since(m_last_heartbeat) >= heartbeat_interval()) {
      if (!heartbeat(progress_json(progress).dump())) return false;
      if (m_preparing) m_store.claim_preparation(m_lease.family_hash, "", m_worker_id, m_options.lease_seconds);
    }
    if (m_current && seconds_since(m_last_checkpoint) >= m_options.checkpoint_every_s) save_checkpoint(*m_current);
    return true;
  }

  double heartbeat_interval() const { return m_options.lease_seconds / 4.0; }

  // False when the worker must stop (m_interruption says why). A busy database skips one beat.
  bool heartbeat(const std::string& progress) {
    m_last_heartbeat = Clock::now();
    try {
      switch (m_store.heartbeat(m_lease.job_id, m_lease.token, progress, m_options.lease_seconds)) {
        case HeartbeatVerdict::proceed: return true;
        case HeartbeatVerdict::lease_lost:
          m_interruption = Interruption::lease_lost;
          return false;
        case HeartbeatVerdict::cancelled:
          m_interruption = Interruption::cancelled;
          return false;
      }
    } catch (const store::StoreError& error) {
      if (!error.busy()) throw;
      log_line("[worker %lld] job %lld: heartbeat skipped, database busy", worker(), job());
    }
    return true;
  }

  void save_checkpoint(const Simulation& simulation) {
    const std::vector<unsigned char> bytes = simulation.checkpoint();
    write_file_atomically(m_checkpoint_path, bytes);
    m_last_checkpoint = Clock::now();
    const Progress p = simulation.progress();
    log_line("[worker %lld] checkpoint job %lld hash %s: %s t=%.1f step %lld, %zu bytes", worker(), job(),
             m_lease.hash.c_str(), phase_name(p.phase), p.phase_time, static_cast<long long>(p.steps), bytes.size());
  }

  void note(const std::string& reason) {
    if (m_store.note(m_lease.job_id, m_lease.token, reason) == WriteOutcome::lease_lost) {
      m_interruption = Interruption::lease_lost;
    }
  }

  std::optional<Simulation> resume_from_checkpoint() {
    if (!std::filesystem::exists(m_checkpoint_path)) return std::nullopt;
    try {
      Simulation simulation = Simulation::restore(m_scene, read_file_bytes(m_checkpoint_path));
      const Progress p = simulation.progress();
      const std::string where = std::string(phase_name(p.phase)) + " t=" + std::to_string(p.phase_time) + " step " +
                                std::to_string(p.steps);
      log_line("[worker %lld] resume job %lld hash %s from its checkpoint at %s", worker(), job(),
               m_lease.hash.c_str(), where.c_str());
      note("resumed from checkpoint at " + where);
      return simulation;
    } catch (const CheckpointError& error) {
      log_line("[worker %lld] job %lld hash %s: damaged checkpoint (%s), restarting from scratch", worker(), job(),
               m_lease.hash.c_str(), error.what());
      note(std::string("damaged checkpoint, restarting from scratch: ") + error.what());
      std::error_code ignored;
      std::filesystem::remove(m_checkpoint_path, ignored);
      return std::nullopt;
    }
  }

  // The job's simulation at the switch to f, from the family's prepared state (preparing it
  // when this worker is first). Returns a finished simulation when preparation itself ended the
  // run (unstable), or nullopt when interrupted (m_interruption set).
  std::optional<Simulation> start_from_prepared() {
    while (m_interruption == Interruption::none) {
      if (shutdown_requested()) {
        m_interruption = Interruption::shutdown;
        break;
      }
      const PreparationClaim claim =
          m_store.claim_preparation(m_lease.family_hash, m_lease.scene_json, m_worker_id, m_options.lease_seconds);
      if (claim == PreparationClaim::ready) {
        try {
          Simulation simulation = Simulation::from_prepared(m_scene, read_file_bytes(m_prepared_path));
          log_line("[worker %lld] job %lld hash %s starts from the prepared state of family %s", worker(), job(),
                   m_lease.hash.c_str(), m_lease.family_hash.c_str());
          return simulation;
        } catch (const std::exception& error) {  // CheckpointError, or the file is gone
          log_line("[worker %lld] job %lld: prepared state of family %s unusable (%s), preparing again", worker(),
                   job(), m_lease.family_hash.c_str(), error.what());
          note("prepared state of family " + m_lease.family_hash + " unusable, preparing again: " + error.what());
          m_store.forget_prepared(m_lease.family_hash);
          std::error_code ignored;
          std::filesystem::remove(m_prepared_path, ignored);
        }
      } else if (claim == PreparationClaim::busy) {
        sleep_interruptibly(std::min(0.2, m_options.poll_seconds));
        if (seconds_since(m_last_heartbeat) >= heartbeat_interval()) {
          heartbeat(nlohmann::json{{"phase", "waiting for the family's preparation"}}.dump());
        }
      } else {
        return prepare();
      }
    }
    return std::nullopt;
  }

  // Holds the family's lock: prepares from scratch, publishes, then restarts from the file so
  // every job takes the same path.
  std::optional<Simulation> prepare() {
    const auto start = Clock::now();
    Simulation simulation(m_scene);
    m_current = &simulation;
    m_preparing = true;
    const bool prepared = simulation.run_until_prepared(hook());
    m_preparing = false;
    m_current = nullptr;
    if (!prepared) {
      // Either the run ended in preparation (unstable: finish() stores that result), or it was
      // interrupted (finish() checkpoints it on shutdown).
      m_store.abandon_preparation(m_lease.family_hash, m_worker_id);
      return simulation;
    }
    const std::vector<unsigned char> bytes = simulation.checkpoint();
    write_file_atomically(m_prepared_path, bytes);
    const std::int64_t particle_steps = simulation.progress().particle_steps;
    m_store.finish_preparation(m_lease.family_hash, m_worker_id, m_prepared_path, particle_steps);
    log_line("[worker %lld] prepared family %s for job %lld: %lld particle-steps in %.2f s", worker(),
             m_lease.family_hash.c_str(), job(), static_cast<long long>(particle_steps), seconds_since(start));
    return Simulation::from_prepared(m_scene, bytes);
  }

  // A job resumed from a checkpoint taken before the switch to f (its preparer died): finish
  // the preparation here and publish it when the family still lacks one.
  void publish_preparation_if_missing(Simulation& simulation) {
    m_current = &simulation;
    const bool prepared = simulation.run_until_prepared(hook());
    if (!prepared) return;
    if (m_store.claim_preparation(m_lease.family_hash, m_lease.scene_json, m_worker_id, m_options.lease_seconds) !=
        PreparationClaim::yours) {
      return;
    }
    write_file_atomically(m_prepared_path, simulation.checkpoint());
    m_store.finish_preparation(m_lease.family_hash, m_worker_id, m_prepared_path, simulation.progress().particle_steps);
    log_line("[worker %lld] published the prepared state of family %s from job %lld", worker(),
             m_lease.family_hash.c_str(), job());
  }

  void finish(std::optional<Simulation>& simulation) {
    switch (m_interruption) {
      case Interruption::shutdown: {
        if (simulation) save_checkpoint(*simulation);
        const std::string reason = "worker " + std::to_string(m_worker_id) + " stopped by signal " +
                                   std::to_string(shutdown_signal());
        const bool released = m_store.release(m_lease.job_id, m_lease.token, reason) == WriteOutcome::applied;
        log_line("[worker %lld] release job %lld hash %s: %s%s", worker(), job(), m_lease.hash.c_str(),
                 reason.c_str(), released ? ", back to queued" : ", but the lease was already lost");
        return;
      }
      case Interruption::lease_lost:
        log_line("[worker %lld] job %lld hash %s: lease lost (expired and taken over, or finished elsewhere); "
                 "stopping without writing",
                 worker(), job(), m_lease.hash.c_str());
        return;
      case Interruption::cancelled:
        log_line("[worker %lld] job %lld hash %s: cancelled, stopping (checkpoint kept for a resubmission)", worker(),
                 job(), m_lease.hash.c_str());
        if (simulation) save_checkpoint(*simulation);
        return;
      case Interruption::none:
        break;
    }
    const nlohmann::json result = simulation->result();
    const WriteOutcome outcome = m_store.complete(m_lease.job_id, m_lease.token, result.dump());
    if (outcome == WriteOutcome::lease_lost) {
      log_line("[worker %lld] job %lld hash %s: finished but the lease was lost; result discarded", worker(), job(),
               m_lease.hash.c_str());
      return;
    }
    std::error_code ignored;
    std::filesystem::remove(m_checkpoint_path, ignored);
    const std::string status = result.value("status", std::string());
    if (status == "unstable") {
      log_line("[worker %lld] fail job %lld hash %s: unstable, not retried: %s", worker(), job(),
               m_lease.hash.c_str(), result.value("reason", std::string()).c_str());
      return;
    }
    const double Q = result.contains("Q") && result["Q"].is_number() ? result["Q"].get<double>() : 0.0;
    log_line("[worker %lld] done job %lld hash %s: %s Q=%.6g particle-steps=%lld wall=%.2f s", worker(), job(),
             m_lease.hash.c_str(), status.c_str(), Q, static_cast<long long>(result.value("particle_steps", 0LL)),
             result.value("wall_seconds", 0.0));
  }

  JobStore& m_store;
  std::int64_t m_worker_id;
  const WorkOptions& m_options;
  Lease m_lease;
  Scene m_scene;
  std::string m_checkpoint_path, m_prepared_path;
  Clock::time_point m_last_heartbeat, m_last_checkpoint;
  Simulation* m_current = nullptr;  // what a periodic checkpoint saves
  bool m_preparing = false;
  Interruption m_interruption = Interruption::none;
};

// One worker process: claims and runs jobs until shutdown, walltime or (with --idle-exit) an
// empty queue. Returns its exit code.
int worker_process(const WorkOptions& options, int slot) {
  JobStore store = JobStore::open(options.db_path);
  const std::int64_t worker_id = store.register_worker(host_name(), ::getpid());
  log_line("[worker %lld] started: process %d of %d, pid %d", static_cast<long long>(worker_id), slot + 1,
           options.procs, static_cast<int>(::getpid()));
  while (!shutdown_requested()) {
    if (options.max_hours > 0.0 && seconds_since(g_started) >= options.max_hours * 3600.0) {
      log_line("[worker %lld] walltime of %g h reached: taking no new jobs", static_cast<long long>(worker_id),
               options.max_hours);
      break;
    }
    std::optional<Lease> lease;
    try {
      lease = store.claim(worker_id, options.lease_seconds);
    } catch (const store::StoreError& error) {
      if (!error.busy()) throw;
      sleep_interruptibly(options.poll_seconds);
      continue;
    }
    if (!lease) {
      if (options.idle_exit) {
        const store::Metrics metrics = store.metrics();
        // A running job may still come back (its worker may die), so wait for it.
        if (metrics.jobs.queued == 0 && metrics.jobs.running == 0) {
          log_line("[worker %lld] nothing left to claim: exiting (--idle-exit)", static_cast<long long>(worker_id));
          break;
        }
      }
      store.worker_heartbeat(worker_id);
      sleep_interruptibly(options.poll_seconds);
      continue;
    }
    const std::int64_t job_id = lease->job_id;
    const std::string token = lease->token;
    try {
      JobRunner(store, worker_id, options, std::move(*lease)).run();
    } catch (const SceneError& error) {
      store.fail(job_id, token, std::string("invalid scene: ") + error.what(), false);
      log_line("[worker %lld] fail job %lld: invalid scene: %s", static_cast<long long>(worker_id),
               static_cast<long long>(job_id), error.what());
    } catch (const std::exception& error) {
      const bool applied = store.fail(job_id, token, error.what(), true) == WriteOutcome::applied;
      log_line("[worker %lld] fail job %lld: %s%s", static_cast<long long>(worker_id), static_cast<long long>(job_id),
               error.what(), applied ? " (will retry while attempts remain)" : " (lease already lost)");
    }
  }
  store.worker_stopped(worker_id);
  log_line("[worker %lld] stopped", static_cast<long long>(worker_id));
  return k_exit_ok;
}

pid_t spawn_worker(const WorkOptions& options, int slot) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("cannot fork a worker process: ") + std::strerror(errno));
  if (pid > 0) return pid;
  // The child: stop (gracefully) if the supervisor dies, and never return into the parent's stack.
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  int code = k_exit_failure;
  try {
    install_shutdown_handlers();
    code = worker_process(options, slot);
  } catch (const std::exception& error) {
    log_line("worker process %d (pid %d): error: %s", slot + 1, static_cast<int>(::getpid()), error.what());
  }
  std::fflush(nullptr);
  ::_exit(code);
}

int supervise(WorkOptions options) {
  g_started = Clock::now();
  if (options.procs <= 0) options.procs = std::max(1u, std::thread::hardware_concurrency());
  std::filesystem::create_directories(options.data_dir);
  {  // Fail fast on a bad path and migrate once, before any fork (no connection crosses a fork).
    JobStore store = JobStore::open(options.db_path);
  }
  install_shutdown_handlers();
  log_line("supervisor pid %d: %d worker processes on %s, data in %s, lease %g s, checkpoint every %g s",
           static_cast<int>(::getpid()), options.procs, options.db_path.c_str(), options.data_dir.c_str(),
           options.lease_seconds, options.checkpoint_every_s);

  struct Slot {
    pid_t pid = 0;
    Clock::time_point started;
    double backoff_s = 0.2;
    std::optional<Clock::time_point> restart_at;
    bool finished = false;
  };
  std::vector<Slot> slots(static_cast<std::size_t>(options.procs));
  for (int i = 0; i < options.procs; ++i) {
    slots[i].pid = spawn_worker(options, i);
    slots[i].started = Clock::now();
  }
  bool forwarded = false;
  std::optional<Clock::time_point> kill_at;
  while (true) {
    if (shutdown_requested() && !forwarded) {
      forwarded = true;
      kill_at = Clock::now() + std::chrono::seconds(30);
      log_line("supervisor: signal %d, stopping the worker processes", shutdown_signal());
      for (Slot& slot : slots) {
        if (slot.pid > 0) ::kill(slot.pid, SIGTERM);
      }
    }
    if (kill_at && Clock::now() > *kill_at) {
      for (Slot& slot : slots) {
        if (slot.pid > 0) ::kill(slot.pid, SIGKILL);
      }
      kill_at.reset();
    }
    int status = 0;
    const pid_t ended = ::waitpid(-1, &status, WNOHANG);
    if (ended > 0) {
      for (std::size_t i = 0; i < slots.size(); ++i) {
        Slot& slot = slots[i];
        if (slot.pid != ended) continue;
        slot.pid = 0;
        const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == k_exit_ok;
        if (clean || forwarded) {
          slot.finished = true;
        } else {
          if (seconds_since(slot.started) > 60.0) slot.backoff_s = 0.2;
          log_line("supervisor: worker process %zu (pid %d) %s %d; restarting in %.1f s", i + 1,
                   static_cast<int>(ended), WIFSIGNALED(status) ? "killed by signal" : "exited with code",
                   WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status), slot.backoff_s);
          slot.restart_at = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                               std::chrono::duration<double>(slot.backoff_s));
          slot.backoff_s = std::min(30.0, slot.backoff_s * 2.0);
        }
      }
    }
    for (std::size_t i = 0; i < slots.size(); ++i) {
      Slot& slot = slots[i];
      if (slot.restart_at && Clock::now() >= *slot.restart_at) {
        slot.restart_at.reset();
        if (forwarded) {
          slot.finished = true;
          continue;
        }
        slot.pid = spawn_worker(options, static_cast<int>(i));
        slot.started = Clock::now();
      }
    }
    if (std::all_of(slots.begin(), slots.end(), [](const Slot& slot) { return slot.finished; })) break;
    if (ended <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  log_line("supervisor: all worker processes ended");
  return k_exit_ok;
}

}  // namespace

void add_work_command(CLI::App& app) {
  g_verb = app.add_subcommand("work", "serve the SQLite job queue with N worker processes");
  g_verb->add_option("--db", g_options.db_path, "job database (SQLite, on a local disk)")->required();
  g_verb->add_option("--data", g_options.data_dir, "folder for checkpoints and prepared states")->required();
  g_verb->add_option("--procs", g_options.procs, "worker processes (default: the number of cores)")
      ->check(CLI::Range(1, 1024));
  g_verb->add_option("--threads", g_options.threads, "threads per worker process")->check(CLI::Range(1, 256));
  g_verb->add_flag("--idle-exit", g_options.idle_exit, "exit when nothing is left to claim");
  g_verb->add_option("--max-hours", g_options.max_hours, "take no new jobs after this many hours (batch walltime)")
      ->check(CLI::NonNegativeNumber);
  g_verb->add_option("--lease-seconds", g_options.lease_seconds, "lease length; heartbeats come every quarter of it")
      ->check(CLI::Range(0.1, 86400.0));
  g_verb->add_option("--checkpoint-every", g_options.checkpoint_every_s, "seconds of wall time between checkpoints")
      ->check(CLI::PositiveNumber);
  g_verb->add_option("--poll-seconds", g_options.poll_seconds, "wait between claims when the queue is empty")
      ->check(CLI::Range(0.01, 3600.0));
}

int run_work_command_if_parsed(CLI::App&) {
  if (g_verb == nullptr || !g_verb->parsed()) return k_exit_invalid;
  try {
    return supervise(g_options);
  } catch (const store::StoreError& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_failure;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_failure;
  }
}

}  // namespace jamflow::worker
