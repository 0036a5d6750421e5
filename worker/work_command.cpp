// `jamflow-worker work`: a supervisor forks N worker processes that serve the job queue, either
// the local SQLite store (--db FILE --data DIR) or a jamflow-server's lease API over HTTP
// (--server URL [--token-file F] --data DIR). The loop below holds a JobQueue (queue/job_queue.hpp)
// and does not know which one it has.
//
// Each worker process registers with the queue and loops: claim one job, run it while a
// LeaseKeeper thread heartbeats well inside the lease on a wall-clock timer, checkpoint it
// through the queue every --checkpoint-every seconds and on SIGTERM/SIGINT, then complete, fail
// or release it. A finished result is spooled on the local disk (ResultSpool) before it is
// delivered and kept until the queue acknowledged it; a queue that cannot answer (busy database,
// unreachable server) is retried with backoff and jitter while the computation goes on. The
// supervisor restarts a worker process that crashed and forwards SIGTERM/SIGINT to the workers.
//
// Shared preparation: a job without a checkpoint of its own starts from its family's prepared
// state. The first worker to need a missing one takes the family's preparation lock
// (JobQueue::claim_preparation), runs Simulation::run_until_prepared() and publishes the state;
// the others wait for it (their LeaseKeeper heartbeats meanwhile), and take the lock over if its
// holder's lock expires.
#include "work_command.hpp"

#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "backoff.hpp"
#include "core_share.hpp"
#include "environment_fault.hpp"
#include "jamflow/checkpoint.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "lease_keeper.hpp"
#include "log_line.hpp"
#include "queue/http_queue.hpp"
#include "queue/sqlite_queue.hpp"
#include "result_spool.hpp"
#include "shutdown_signal.hpp"
#include "worker_cli.hpp"

namespace jamflow::worker {

namespace {

using Clock = std::chrono::steady_clock;

struct WorkOptions {
  std::string db_path;     // the local SQLite queue, or
  std::string server_url;  // the server's lease API
  std::string token_file;
  std::string data_dir;
  int procs = 0;           // 0: the number of cores
  int threads = 1;         // per core the process holds (its own, and the idle siblings' it borrows)
  bool lend_cores = true;  // a running job borrows the cores of sibling processes without a job
  // Lending only to scenes of at least this many disks: below a few thousand the kernel's
  // barriers eat the second thread (docs/performance.md: 1.02x at 1,828 disks, 1.38x at 7,312).
  std::int64_t lend_min_disks = 4000;
  bool idle_exit = false;
  bool create = false;     // create the database when missing (otherwise only the server does)
  double max_hours = 0.0;  // 0: no walltime
  double lease_seconds = 60.0;
  double checkpoint_every_s = 300.0;
  double log_every_s = 120.0;  // a running job's progress line, this often (wall clock)
  double poll_seconds = 1.0;
};

WorkOptions g_options;
// The supervisor's table of lent cores, mapped before the first fork (null with --no-core-lending).
CoreShare* g_cores = nullptr;
// With --db: the database the supervisor found (or created) and pinned; every worker process
// opens its queue from it.
std::optional<SqliteQueueSource> g_sqlite_source;
CLI::App* g_verb = nullptr;
// When the supervisor started: --max-hours counts from here, also in restarted worker processes.
std::chrono::steady_clock::time_point g_started;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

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

// The first call (the supervisor's, before any fork) finds and pins the --db file; later calls,
// in forked worker processes too, open that same file or throw QueueGone.
std::unique_ptr<JobQueue> open_queue(const WorkOptions& options) {
  if (!options.server_url.empty()) return open_http_queue(options.server_url, options.token_file);
  if (!g_sqlite_source) {
    g_sqlite_source.emplace(options.db_path, options.data_dir,
                            options.create ? DatabaseCreation::when_missing : DatabaseCreation::never);
  }
  return g_sqlite_source->open();
}

// Calls `call` until the queue answers; QueueUnavailable waits with backoff and jitter. Gives up
// (nullopt) on shutdown.
template <class Call>
auto until_answered(const char* what, long long worker_id, Call call) -> std::optional<decltype(call())> {
  Backoff backoff;
  while (!shutdown_requested()) {
    try {
      return call();
    } catch (const QueueUnavailable& error) {
      const double wait = backoff.next();
      log_warn("worker=%lld %s: queue unavailable, retrying in %.1f s: %s", worker_id, what, wait, error.what());
      sleep_interruptibly(wait);
    }
  }
  return std::nullopt;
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

// Delivers one spooled result; true once the queue answered (then the entry is forgotten).
bool deliver(JobQueue& queue, ResultSpool& spool, const SpooledResult& entry, long long worker_id) {
  try {
    const WriteVerdict verdict = queue.complete(entry.lease, entry.result_json);
    spool.forget(entry);
    if (verdict == WriteVerdict::lease_lost) {
      log_warn("worker=%lld job=%lld hash=%s: result refused, the lease was lost (taken over, or this result "
               "was already stored by an earlier delivery)",
               worker_id, static_cast<long long>(entry.lease.job_id), entry.lease.hash.c_str());
      return true;
    }
    const nlohmann::json result = nlohmann::json::parse(entry.result_json);
    const std::string status = result.value("status", std::string());
    if (status == "unstable") {
      log_error("worker=%lld fail job=%lld hash=%s: unstable, not retried: %s", worker_id,
                static_cast<long long>(entry.lease.job_id), entry.lease.hash.c_str(),
                result.value("reason", std::string()).c_str());
      return true;
    }
    const double Q = result.contains("Q") && result["Q"].is_number() ? result["Q"].get<double>() : 0.0;
    log_line("worker=%lld done job=%lld hash=%s: %s Q=%.6g particle-steps=%lld wall=%.2f s", worker_id,
             static_cast<long long>(entry.lease.job_id), entry.lease.hash.c_str(), status.c_str(), Q,
             static_cast<long long>(result.value("particle_steps", 0LL)), result.value("wall_seconds", 0.0));
    return true;
  } catch (const QueueUnavailable& error) {
    log_warn("worker=%lld job=%lld: result kept in %s until the queue answers: %s", worker_id,
             static_cast<long long>(entry.lease.job_id), entry.path.c_str(), error.what());
    return false;
  }
}

// Delivers every spooled result, waiting with backoff until the queue answers; on shutdown
// what is left stays spooled for the next start on this folder.
void deliver_spooled(JobQueue& queue, ResultSpool& spool, long long worker_id) {
  for (const SpooledResult& entry : spool.pending()) {
    Backoff backoff;
    while (!deliver(queue, spool, entry, worker_id)) {
      if (shutdown_requested()) return;
      sleep_interruptibly(backoff.next());
    }
  }
}

// Why a run stopped before its end.
enum class Interruption { none, shutdown, lease_lost, cancelled };

// Runs one claimed job to its end, or until shutdown, a lost lease or a cancellation.
class JobRunner {
 public:
  JobRunner(JobQueue& queue, ResultSpool& spool, std::int64_t worker_id, const WorkOptions& options, JobLease lease,
            int slot)
      : m_queue(queue), m_spool(spool), m_worker_id(worker_id), m_options(options), m_lease(std::move(lease)),
        m_slot(slot) {
    m_scene = parse_scene_text(m_lease.scene_json);
    m_scene.threads = m_options.threads;
    m_lends = g_cores != nullptr && particle_count(m_scene) >= m_options.lend_min_disks;
  }

  void run() {
    log_line("worker=%lld claim job=%lld hash=%s attempt %d: phi0=%g H=%g L=%d f=%g N=%lld", worker(), job(),
             m_lease.hash.c_str(), m_lease.attempt, m_scene.phi0, m_scene.H, m_scene.L, m_scene.f,
             static_cast<long long>(particle_count(m_scene)));
    LeaseKeeper keeper(m_queue, m_lease, m_worker_id, m_options.lease_seconds, m_options.lease_seconds / 4.0);
    m_keeper = &keeper;
    m_last_checkpoint = Clock::now();
    m_last_progress_log = Clock::now();
    std::optional<Simulation> simulation = resume_from_checkpoint();
    const bool resumed = simulation.has_value();
    if (!simulation && m_interruption == Interruption::none) {
      // A static scene without stop.prepare never reaches the preparation flow: it is its own
      // relaxation, run from the placement (the family's prepared state would be a flowed packing).
      if (shares_preparation(m_scene)) {
        simulation = start_from_prepared();
      } else {
        simulation.emplace(m_scene);
      }
    }
    if (simulation && !simulation->done() && m_interruption == Interruption::none) {
      m_current = &*simulation;
      if (resumed && shares_preparation(m_scene) && simulation->progress().phase != Phase::produce &&
          !simulation->prepared()) {
        publish_preparation_if_missing(*simulation);
      }
      if (m_interruption == Interruption::none && !simulation->done()) simulation->run(hook());
      m_current = nullptr;
    }
    if (g_cores != nullptr) g_cores->return_borrowed(m_slot);  // before the delivery, which may wait
    m_keeper = nullptr;
    finish(simulation);
  }

 private:
  long long worker() const { return static_cast<long long>(m_worker_id); }
  long long job() const { return static_cast<long long>(m_lease.job_id); }

  ProgressHook hook() {
    return [this](const Progress& progress) { return tick(progress); };
  }

  // The lease keeper's verdict, as an interruption; false when the run must stop.
  bool lease_holds() {
    if (shutdown_requested()) {
      m_interruption = Interruption::shutdown;
      return false;
    }
    switch (m_keeper->verdict()) {
      case LeaseVerdict::proceed: return true;
      case LeaseVerdict::lease_lost: m_interruption = Interruption::lease_lost; return false;
      case LeaseVerdict::cancelled: m_interruption = Interruption::cancelled; return false;
    }
    return true;
  }

  // Called about once per unit of simulated time: progress for the next heartbeat, checkpoints,
  // stop requests. The heartbeats themselves come from the LeaseKeeper's timer.
  bool tick(const Progress& progress) {
    if (seconds_since(m_last_publish) >= k_publish_every_s) {
      m_keeper->publish(progress_json(progress).dump());
      m_last_publish = Clock::now();
    }
    if (seconds_since(m_last_progress_log) >= m_options.log_every_s) log_progress(progress);
    if (m_lends && m_current && seconds_since(m_last_rebalance) >= k_rebalance_every_s) rebalance_cores();
    if (!lease_holds()) return false;
    if (m_current && seconds_since(m_last_checkpoint) >= m_options.checkpoint_every_s) save_checkpoint(*m_current);
    return true;
  }

  // Borrows idle sibling cores and hands back the ones their owners want (CoreShare); the
  // kernel's threads follow from the next step on, without changing the result.
  void rebalance_cores() {
    m_last_rebalance = Clock::now();
    const int cores = g_cores->rebalance(m_slot);
    // Never more threads than the machine has cores (more processes than cores: no gain).
    const int machine = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const int threads = std::max(m_options.threads, std::min(cores * m_options.threads, machine));
    if (m_current->scene().threads != threads) m_current->set_threads(threads);
    if (cores != m_cores_logged) {
      log_line("worker=%lld job=%lld hash=%s: %d thread%s on %d core%s (%d lent by idle sibling processes)", worker(),
               job(), m_lease.hash.c_str(), threads, threads == 1 ? "" : "s", cores, cores == 1 ? "" : "s", cores - 1);
      m_cores_logged = cores;
    }
  }

  // Every --log-every seconds: where the run is. drift is the relative change of the window's
  // Q estimate since the previous progress line of this job (empty on the first).
  void log_progress(const Progress& p) {
    m_last_progress_log = Clock::now();
    const bool comparable = std::isfinite(m_logged_Q_estimate) && p.Q_estimate != 0.0;
    const double drift = comparable ? (p.Q_estimate - m_logged_Q_estimate) / std::abs(p.Q_estimate) : 0.0;
    m_logged_Q_estimate = p.phase == Phase::produce ? p.Q_estimate : std::nan("");
    char drift_text[32] = "-";
    if (comparable) std::snprintf(drift_text, sizeof drift_text, "%+.3g", drift);
    log_line("worker=%lld job=%lld hash=%s progress: phase=%s t=%.1f production=%.1f/%g Q=%.6g Q_estimate=%.6g "
             "drift=%s steps=%lld rate=%.3g particle-steps/s",
             worker(), job(), m_lease.hash.c_str(), phase_name(p.phase), p.phase_time, p.production_time, p.max_time,
             p.Q, p.Q_estimate, drift_text, static_cast<long long>(p.steps), p.particle_steps_per_s);
  }

  // A checkpoint the queue could not take now (unavailable, or its write failed: disk full,
  // read-only folder) is retried at the next interval; the run goes on either way.
  void save_checkpoint(const Simulation& simulation) {
    const std::vector<unsigned char> bytes = simulation.checkpoint();
    m_last_checkpoint = Clock::now();
    const Progress p = simulation.progress();
    try {
      m_queue.store_checkpoint(m_lease, bytes);
    } catch (const QueueUnavailable& error) {
      log_warn("worker=%lld checkpoint job=%lld not stored, the queue is unavailable: %s", worker(), job(),
               error.what());
      return;
    } catch (const std::exception& error) {
      log_line("worker=%lld checkpoint job=%lld not written (%s); the run goes on, next try in %g s", worker(), job(),
               error.what(), m_options.checkpoint_every_s);
      return;
    }
    log_line("worker=%lld checkpoint job=%lld hash=%s: %s t=%.1f step %lld, %zu bytes", worker(), job(),
             m_lease.hash.c_str(), phase_name(p.phase), p.phase_time, static_cast<long long>(p.steps), bytes.size());
  }

  void note(const std::string& reason) {
    try {
      if (m_queue.note(m_lease, reason) == WriteVerdict::lease_lost) m_interruption = Interruption::lease_lost;
    } catch (const QueueUnavailable& error) {
      log_warn("worker=%lld job=%lld: note not stored (%s): %s", worker(), job(), error.what(), reason.c_str());
    }
  }

  std::optional<Simulation> resume_from_checkpoint() {
    std::optional<Bytes> bytes;
    const auto fetched =
        until_answered("fetch checkpoint", worker(), [&] { return m_queue.fetch_checkpoint(m_lease); });
    if (!fetched) {
      m_interruption = Interruption::shutdown;
      return std::nullopt;
    }
    bytes = *fetched;
    if (!bytes) return std::nullopt;
    try {
      Simulation simulation = Simulation::restore(m_scene, *bytes);
      const Progress p = simulation.progress();
      const std::string where =
          std::string(phase_name(p.phase)) + " t=" + std::to_string(p.phase_time) + " step " + std::to_string(p.steps);
      log_line("worker=%lld resume job=%lld hash=%s from its checkpoint at %s", worker(), job(), m_lease.hash.c_str(),
               where.c_str());
      note("resumed from checkpoint at " + where);
      return simulation;
    } catch (const CheckpointError& error) {
      log_warn("worker=%lld job=%lld hash=%s: damaged checkpoint (%s), restarting from scratch", worker(), job(),
               m_lease.hash.c_str(), error.what());
      note(std::string("damaged checkpoint, restarting from scratch: ") + error.what());
      try {
        m_queue.drop_checkpoint(m_lease);
      } catch (const QueueUnavailable&) {
        // the next good checkpoint replaces it
      }
      return std::nullopt;
    }
  }

  // The job's simulation at the switch to f, from the family's prepared state (preparing it
  // when this worker is first). Returns a finished simulation when preparation itself ended the
  // run (unstable), or nullopt when interrupted (m_interruption set).
  std::optional<Simulation> start_from_prepared() {
    Backoff backoff(0.2, 30.0);
    while (lease_holds()) {
      PreparationTurn turn = PreparationTurn::busy;
      try {
        turn = m_queue.claim_preparation(m_lease, m_worker_id, m_options.lease_seconds);
      } catch (const QueueUnavailable& error) {
        const double wait = backoff.next();
        log_line("worker=%lld job=%lld: preparation lock unavailable, retrying in %.1f s: %s", worker(), job(), wait,
                 error.what());
        sleep_interruptibly(wait);
        continue;
      }
      if (turn == PreparationTurn::ready) {
        try {
          const std::optional<Bytes> bytes = m_queue.fetch_prepared(m_lease);
          if (!bytes) throw CheckpointError("the prepared state is listed but missing");
          Simulation simulation = Simulation::from_prepared(m_scene, *bytes);
          log_line("worker=%lld job=%lld hash=%s starts from the prepared state of family=%s", worker(), job(),
                   m_lease.hash.c_str(), m_lease.family_hash.c_str());
          return simulation;
        } catch (const QueueUnavailable& error) {
          sleep_interruptibly(backoff.next());
        } catch (const std::exception& error) {  // CheckpointError, or the file is gone
          log_warn("worker=%lld job=%lld: prepared state of family=%s unusable (%s), preparing again", worker(), job(),
                   m_lease.family_hash.c_str(), error.what());
          note("prepared state of family " + m_lease.family_hash + " unusable, preparing again: " + error.what());
          try {
            m_queue.forget_prepared(m_lease);
          } catch (const QueueUnavailable&) {
            sleep_interruptibly(backoff.next());
          }
        }
      } else if (turn == PreparationTurn::busy) {
        sleep_interruptibly(std::min(0.2, m_options.poll_seconds));
        m_keeper->publish(nlohmann::json{{"phase", "waiting for the family's preparation"}}.dump());
      } else {
        return prepare();
      }
    }
    return std::nullopt;
  }

  // Holds the family's lock: prepares from scratch, publishes, then restarts from the state so
  // every job takes the same path.
  std::optional<Simulation> prepare() {
    const auto start = Clock::now();
    Simulation simulation(m_scene);
    m_current = &simulation;
    m_keeper->set_preparing(true);
    const bool prepared = simulation.run_until_prepared(hook());
    m_keeper->set_preparing(false);
    m_current = nullptr;
    if (!prepared) {
      // Either the run ended in preparation (unstable: finish() stores that result), or it was
      // interrupted (finish() checkpoints it on shutdown).
      try {
        m_queue.abandon_preparation(m_lease, m_worker_id);
      } catch (const QueueUnavailable&) {
        // the lock expires by itself
      }
      return simulation;
    }
    const std::vector<unsigned char> bytes = simulation.checkpoint();
    const std::int64_t particle_steps = simulation.progress().particle_steps;
    try {
      m_queue.store_prepared(m_lease, m_worker_id, bytes, particle_steps);
      log_line("worker=%lld prepared family=%s for job=%lld: %lld particle-steps in %.2f s", worker(),
               m_lease.family_hash.c_str(), job(), static_cast<long long>(particle_steps), seconds_since(start));
    } catch (const QueueUnavailable& error) {
      log_warn("worker=%lld prepared family=%s but could not publish it (%s); this job goes on from it", worker(),
               m_lease.family_hash.c_str(), error.what());
    }
    return Simulation::from_prepared(m_scene, bytes);
  }

  // A job resumed from a checkpoint taken before the switch to f (its preparer died): finish
  // the preparation here and publish it when the family still lacks one.
  void publish_preparation_if_missing(Simulation& simulation) {
    m_current = &simulation;
    const bool prepared = simulation.run_until_prepared(hook());
    if (!prepared) return;
    try {
      if (m_queue.claim_preparation(m_lease, m_worker_id, m_options.lease_seconds) != PreparationTurn::yours) return;
      m_queue.store_prepared(m_lease, m_worker_id, simulation.checkpoint(), simulation.progress().particle_steps);
    } catch (const QueueUnavailable&) {
      return;  // another job of the family prepares it later
    }
    log_line("worker=%lld published the prepared state of family=%s from job=%lld", worker(),
             m_lease.family_hash.c_str(), job());
  }

  void finish(std::optional<Simulation>& simulation) {
    switch (m_interruption) {
      case Interruption::shutdown: {
        if (simulation) save_checkpoint(*simulation);
        const std::string reason =
            "worker " + std::to_string(m_worker_id) + " stopped by signal " + std::to_string(shutdown_signal());
        std::optional<WriteVerdict> verdict;
        try {
          verdict = m_queue.release(m_lease, reason);
        } catch (const QueueUnavailable& error) {
          log_warn("worker=%lld release job=%lld: queue unavailable (%s); its lease will expire", worker(), job(),
                   error.what());
          return;
        }
        log_line("worker=%lld release job=%lld hash=%s: %s%s", worker(), job(), m_lease.hash.c_str(), reason.c_str(),
                 *verdict == WriteVerdict::applied ? ", back to queued" : ", but the lease was already lost");
        return;
      }
      case Interruption::lease_lost:
        log_warn("worker=%lld job=%lld hash=%s: lease lost (expired and taken over, or finished elsewhere); "
                 "stopping without writing",
                 worker(), job(), m_lease.hash.c_str());
        return;
      case Interruption::cancelled:
        log_line("worker=%lld job=%lld hash=%s: cancelled, stopping (checkpoint kept for a resubmission)", worker(),
                 job(), m_lease.hash.c_str());
        if (simulation) save_checkpoint(*simulation);
        return;
      case Interruption::none: break;
    }
    // Spooled first: from here on the result survives an unreachable queue, a signal or a crash.
    // A spool the disk cannot take (full, read-only) does not cost the result: it goes to the
    // queue directly.
    const std::string result_json = simulation->result().dump();
    SpooledResult entry{m_lease, result_json, ""};
    try {
      entry = m_spool.keep(m_lease, result_json);
    } catch (const std::exception& error) {
      const auto fault = environment_fault(error);
      if (!fault) throw;
      log_line("worker=%lld job=%lld: result not spooled (%s: %s); delivering it directly", worker(), job(),
               fault->c_str(), error.what());
    }
    Backoff backoff;
    while (!deliver(m_queue, m_spool, entry, worker())) {
      if (shutdown_requested()) return;  // stays spooled; the next start on this folder delivers it
      sleep_interruptibly(backoff.next());
    }
    try {
      m_queue.drop_checkpoint(m_lease);
    } catch (const QueueUnavailable&) {
      // a done job's checkpoint is never read again
    }
  }

  JobQueue& m_queue;
  ResultSpool& m_spool;
  std::int64_t m_worker_id;
  const WorkOptions& m_options;
  JobLease m_lease;
  Scene m_scene;
  // The progress the next heartbeat sends is refreshed this often (a JSON dump per tick would
  // cost more than the steps of a small scene).
  static constexpr double k_publish_every_s = 0.05;
  // How often a running job looks at the core table: the longest a sibling that claimed a job
  // waits for its core.
  static constexpr double k_rebalance_every_s = 0.2;
  int m_slot;            // this process's index under the supervisor: its own core in g_cores
  bool m_lends = false;  // this job borrows idle cores (lending on, and the scene large enough)
  int m_cores_logged = 1;
  Clock::time_point m_last_rebalance{};
  Clock::time_point m_last_checkpoint;
  Clock::time_point m_last_publish{};
  Clock::time_point m_last_progress_log{};
  double m_logged_Q_estimate = std::nan("");
  LeaseKeeper* m_keeper = nullptr;  // alive for the whole of run()
  Simulation* m_current = nullptr;  // what a periodic checkpoint saves
  Interruption m_interruption = Interruption::none;
};

// One worker process: claims and runs jobs until shutdown, walltime or (with --idle-exit) an
// empty queue. Returns its exit code.
int worker_process(const WorkOptions& options, int slot) {
  std::unique_ptr<JobQueue> queue;
  try {
    queue = open_queue(options);
  } catch (const QueueGone& gone) {  // a restarted process never adopts another database
    log_line("worker process %d: not starting: %s", slot + 1, gone.what());
    return k_exit_ok;
  }
  ResultSpool spool(options.data_dir);
  const auto registered =
      until_answered("register", 0, [&] { return queue->register_worker(host_name(), ::getpid()); });
  if (!registered) return k_exit_ok;
  const std::int64_t worker_id = *registered;
  const long long id = static_cast<long long>(worker_id);
  log_line("worker=%lld started: process %d of %d, pid %d, queue %s", id, slot + 1, options.procs,
           static_cast<int>(::getpid()), queue->describe().c_str());
  deliver_spooled(*queue, spool, id);
  Backoff backoff;
  Backoff environment_backoff(1.0, 120.0);  // after a job released for an environment fault
  while (!shutdown_requested()) {
    if (options.max_hours > 0.0 && seconds_since(g_started) >= options.max_hours * 3600.0) {
      log_line("worker=%lld walltime of %g h reached: taking no new jobs", id, options.max_hours);
      break;
    }
    std::optional<JobLease> lease;
    try {
      lease = queue->claim(worker_id, options.lease_seconds);
      backoff.reset();
    } catch (const QueueGone& gone) {
      log_line("worker=%lld stopping: %s", id, gone.what());
      break;
    } catch (const QueueUnavailable& error) {
      const double wait = backoff.next();
      log_warn("worker=%lld claim: queue unavailable, retrying in %.1f s: %s", id, wait, error.what());
      sleep_interruptibly(wait);
      continue;
    }
    if (!lease) {
      try {
        if (options.idle_exit) {
          const QueueBacklog backlog = queue->backlog();
          // A running job may still come back (its worker may die), so wait for it.
          if (backlog.queued == 0 && backlog.running == 0) {
            log_line("worker=%lld nothing left to claim: exiting (--idle-exit)", id);
            break;
          }
        }
        queue->worker_alive(worker_id);
      } catch (const QueueUnavailable&) {
        // asked again after the poll
      }
      sleep_interruptibly(options.poll_seconds);
      continue;
    }
    const JobLease held = *lease;
    const long long job = static_cast<long long>(held.job_id);
    try {
      // Its own core back first (a sibling may have borrowed it while this process waited): at
      // most a quarter lease (no heartbeat goes out yet) and 5 s; then it starts on one thread.
      const CoreLease own_core(
          g_cores, slot,
          std::chrono::milliseconds(static_cast<long long>(1000.0 * std::min(5.0, options.lease_seconds / 4.0))));
      JobRunner(*queue, spool, worker_id, options, std::move(*lease), slot).run();
      environment_backoff.reset();
    } catch (const SceneError& error) {
      until_answered("fail", id,
                     [&] { return queue->fail(held, std::string("invalid scene: ") + error.what(), false); });
      log_error("worker=%lld fail job=%lld: invalid scene: %s", id, job, error.what());
    } catch (const std::exception& error) {
      if (const auto fault = environment_fault(error)) {
        // The machine's fault, not the job's: back to queued without spending the attempt, and
        // wait before the next claim so a full or read-only disk does not spin through the queue.
        const std::string reason = "environment fault on this worker (" + *fault + "): " + error.what();
        until_answered("release", id, [&] { return queue->release(held, reason); });
        const double wait = environment_backoff.next();
        log_line("worker=%lld release job=%lld without spending its attempt: %s; next claim in %.1f s", id, job,
                 reason.c_str(), wait);
        sleep_interruptibly(wait);
        continue;
      }
      const auto verdict = until_answered("fail", id, [&] { return queue->fail(held, error.what(), true); });
      std::string outcome = " (lease already lost)";
      if (verdict && *verdict == WriteVerdict::applied) {
        if (held.max_attempts <= 0) {
          outcome = " (attempt " + std::to_string(held.attempt) + "; queued again only if attempts remain)";
        } else if (held.attempt >= held.max_attempts) {
          outcome = " (attempt " + std::to_string(held.attempt) + " of " + std::to_string(held.max_attempts) +
                    ", the last: the job is failed)";
        } else {
          outcome = " (attempt " + std::to_string(held.attempt) + " of " + std::to_string(held.max_attempts) +
                    ", will retry)";
        }
      }
      log_error("worker=%lld fail job=%lld: %s%s", id, job, error.what(), outcome.c_str());
    }
  }
  try {
    queue->worker_stopped(worker_id);
  } catch (const QueueUnavailable&) {
    // the server sees it as silent soon enough
  }
  log_line("worker=%lld stopped", id);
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
    log_error("worker process %d (pid %d): error: %s", slot + 1, static_cast<int>(::getpid()), error.what());
  }
  std::fflush(nullptr);
  ::_exit(code);
}

int supervise(WorkOptions options) {
  g_started = Clock::now();
  if (options.procs <= 0) options.procs = std::max(1u, std::thread::hardware_concurrency());
  std::filesystem::create_directories(options.data_dir);
  {  // Fail fast on a bad path or URL (and migrate once) before any fork: nothing crosses a fork.
    std::unique_ptr<JobQueue> queue = open_queue(options);
  }
  install_shutdown_handlers();
  log_line("supervisor pid %d: %d worker processes on %s, data in %s, lease %g s, checkpoint every %g s",
           static_cast<int>(::getpid()), options.procs,
           (options.server_url.empty() ? options.db_path : options.server_url).c_str(), options.data_dir.c_str(),
           options.lease_seconds, options.checkpoint_every_s);

  struct Slot {
    pid_t pid = 0;
    Clock::time_point started;
    double backoff_s = 0.2;
    std::optional<Clock::time_point> restart_at;
    bool finished = false;
  };
  std::vector<Slot> slots(static_cast<std::size_t>(options.procs));
  std::optional<CoreShare> cores;
  if (options.lend_cores && options.procs > 1) {
    cores.emplace(options.procs);
    g_cores = &*cores;  // inherited by every fork
  }
  struct ForgetCores {
    ~ForgetCores() { g_cores = nullptr; }  // the table is unmapped with `cores`, also on a throw
  } forget_cores;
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
        if (cores) cores->forget(static_cast<int>(i));  // what a dead process held is free
        const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == k_exit_ok;
        if (clean || forwarded) {
          slot.finished = true;
        } else {
          if (seconds_since(slot.started) > 60.0) slot.backoff_s = 0.2;
          log_warn("supervisor: worker process %zu (pid %d) %s %d; restarting in %.1f s", i + 1,
                   static_cast<int>(ended), WIFSIGNALED(status) ? "killed by signal" : "exited with code",
                   WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status), slot.backoff_s);
          slot.restart_at =
              Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(slot.backoff_s));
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
  g_verb = app.add_subcommand("work", "serve the job queue (local SQLite, or a server over HTTP) with N processes");
  CLI::Option* db = g_verb->add_option("--db", g_options.db_path, "job database (SQLite, on a local disk)");
  CLI::Option* server =
      g_verb->add_option("--server", g_options.server_url, "lease jobs from this jamflow-server (http://HOST:PORT)");
  db->excludes(server);
  server->excludes(db);
  g_verb->add_option("--token-file", g_options.token_file, "with --server: file holding the server's bearer token")
      ->needs(server)
      ->check(CLI::ExistingFile);
  g_verb
      ->add_option("--data", g_options.data_dir,
                   "folder for checkpoints and prepared states (with --db) or for results not yet delivered "
                   "(with --server)")
      ->required();
  g_verb->add_option("--procs", g_options.procs, "worker processes (default: the number of cores)")
      ->check(CLI::Range(1, 1024));
  g_verb
      ->add_option("--threads", g_options.threads,
                   "kernel threads per core a worker process holds: its own, and those of idle sibling processes "
                   "it borrows")
      ->check(CLI::Range(1, 256));
  g_verb->add_flag("!--no-core-lending", g_options.lend_cores,
                   "one core per worker process, never more: no borrowing of the cores of idle siblings");
  g_verb
      ->add_option("--lend-min-disks", g_options.lend_min_disks,
                   "lend idle cores only to jobs of at least this many disks (smaller scenes gain nothing)")
      ->capture_default_str()
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
  g_verb->add_flag("--idle-exit", g_options.idle_exit, "exit when nothing is left to claim");
  g_verb->add_flag("--create", g_options.create, "create the job database when it does not exist (else an error)")
      ->needs(db);
  g_verb->add_option("--max-hours", g_options.max_hours, "take no new jobs after this many hours (batch walltime)")
      ->check(CLI::NonNegativeNumber);
  g_verb->add_option("--lease-seconds", g_options.lease_seconds, "lease length; heartbeats come every quarter of it")
      ->check(CLI::Range(0.1, 86400.0));
  g_verb->add_option("--checkpoint-every", g_options.checkpoint_every_s, "seconds of wall time between checkpoints")
      ->check(CLI::PositiveNumber);
  g_verb
      ->add_option("--log-every", g_options.log_every_s,
                   "seconds of wall time between a running job's progress lines (phase, time, Q, drift)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  g_verb->add_option("--poll-seconds", g_options.poll_seconds, "wait between claims when the queue is empty")
      ->check(CLI::Range(0.01, 3600.0));
}

int run_work_command_if_parsed(CLI::App&) {
  if (g_verb == nullptr || !g_verb->parsed()) return k_exit_invalid;
  if (g_options.db_path.empty() == g_options.server_url.empty()) {
    std::fprintf(stderr, "error: work needs exactly one of --db FILE (local queue) or --server URL (lease API)\n");
    return k_exit_invalid;
  }
  try {
    return supervise(g_options);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "error: %s\n", error.what());
    return k_exit_failure;
  }
}

}  // namespace jamflow::worker
