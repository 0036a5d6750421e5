// The job store: sweeps, jobs, leases, results and workers in one SQLite file (schema/queue.sql).
//
// One library used by the HTTP server (submit, list, cancel, metrics) and by the workers (claim,
// heartbeat, complete, fail, release). Every process opens its own JobStore on the same file;
// SQLite's WAL and BEGIN IMMEDIATE transactions make the queue operations atomic across
// processes. The file must live on a local disk: WAL does not work over network file systems.
//
// Times are wall-clock seconds since the Unix epoch (double). JSON values travel as text
// (compact dumps); the store parses only what it needs (scenes, and a result's "status",
// "reason", "particle_steps" and "relaxed.plate_pressure").
//
// Thread safety: one object may be shared by threads. Writes go through one writer connection
// guarded by an internal mutex (serialised); the read methods (list_*, get_*, sweep_jobs,
// metrics, held_lease, integrity_check) each borrow a read-only connection
// of their own from a pool, so under WAL they run in parallel with each other and with writes,
// and see everything committed before they began.
//
// Failures:
// - an invalid scene at submit: jamflow::SceneError, field named as "scenes[i].<field>";
//   other invalid arguments (negative priority and the like): std::invalid_argument;
// - the database cannot be opened, is damaged, has a newer schema, or stays busy beyond the
//   busy timeout, or a submitted scene's hash matches a stored job of another canonical text
//   (a hash collision): StoreError (busy() tells the last case apart; the HTTP edge maps it to 503,
//   a worker retries);
// - a submission that would take the queued jobs past SweepSubmission::max_queued_jobs:
//   QueueFull, and nothing is written;
// - expected outcomes of queue operations (no job to claim, lease lost, unknown id) are
//   return values, never exceptions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace jamflow::store {

class StoreError : public std::runtime_error {
 public:
  StoreError(const std::string& message, bool busy = false) : std::runtime_error(message), m_busy(busy) {}
  bool busy() const { return m_busy; }

 private:
  bool m_busy;
};

// A submission would take the number of queued jobs past the cap; nothing was written.
class QueueFull : public std::runtime_error {
 public:
  QueueFull(std::int64_t queued, std::int64_t adding, std::int64_t cap);
  std::int64_t queued() const { return m_queued; }
  std::int64_t adding() const { return m_adding; }
  std::int64_t cap() const { return m_cap; }

 private:
  std::int64_t m_queued, m_adding, m_cap;
};

// queued -> running -> done | failed | cancelled. A running job goes back to queued when its
// lease expires or its worker releases it (SIGTERM).
enum class JobState { queued, running, done, failed, cancelled };
const char* job_state_name(JobState state);
// "queued", "running", ...; nullopt for anything else.
std::optional<JobState> parse_job_state(std::string_view name);

struct StateCounts {
  std::int64_t queued = 0, running = 0, done = 0, failed = 0, cancelled = 0;
  std::int64_t total() const { return queued + running + done + failed + cancelled; }
};

// ---- submitting and reading sweeps ----

struct SweepSubmission {
  std::string name;
  std::string request_json = "{}";  // the request as the client sent it, kept verbatim
  int priority = 0;                 // higher is claimed first; 0..1000
  int max_attempts = 3;             // for jobs this sweep creates; 1..100
  // Scenes as JSON text (canonical or not: the store canonicalises them with
  // jamflow::parse_scene + canonical_text and identifies each by jamflow::scene_hash; an
  // existing job is reused only when its stored canonical text is the same, physics version
  // included).
  std::vector<std::string> scenes;
  // At most this many jobs queued in the whole store once the sweep is in (0: no cap). Counted
  // as the jobs queued now plus those this sweep would queue (new, or requeued from cancelled or
  // failed); past it the submission is refused with QueueFull.
  std::int64_t max_queued_jobs = 0;
  // The sweep this one is a child of: the f_c search's driver submits each round so. Its jobs
  // then count in the parent's group (list_sweep_jobs, computed_particle_steps). The store takes
  // it as given and reads nothing of request_json.
  std::optional<std::int64_t> parent_id = std::nullopt;
};

struct SubmitResult {
  std::int64_t sweep_id = 0;
  std::vector<std::int64_t> job_ids;  // job_ids[i] runs scenes[i] (equal scenes share an id)
  std::int64_t jobs = 0;              // distinct jobs in the sweep
  // Distinct jobs that already existed (queued, running, done, or failed as unstable) and were
  // linked instead of created. A linked job that is done answers from its stored result; an
  // existing cancelled or retryably failed job is queued again with fresh attempts (and counts
  // here too, since its row, checkpoint and history are reused).
  std::int64_t reused = 0;
};

struct SweepInfo {
  std::int64_t id = 0;
  std::string name;
  std::string request_json;
  int priority = 0;
  double created_at = 0.0;
  std::optional<double> cancelled_at;  // set once cancel_sweep ran
  StateCounts counts;                  // its jobs by state
  // Sum of result particle_steps over its done jobs: each job's family preparation counted once
  // per job. /v1/sweeps shows computed_particle_steps instead.
  std::int64_t particle_steps_done = 0;
  double particle_steps_per_s = 0.0;  // sum of its running jobs' last heartbeat rates
  // The sweep it was submitted as a child of (SweepSubmission::parent_id): an fc_search's
  // rounds; nullopt on every other.
  std::optional<std::int64_t> parent_id;
  // The newest history event (job_events id) of its jobs; 0 without one. It grows whenever one
  // of its jobs changes state, gets a result or an error, or is noted; never on a heartbeat. An
  // analysis of the sweep's jobs that saw this id needs no second look until it changes.
  std::int64_t last_event_id = 0;
};

struct JobInfo {
  std::int64_t id = 0;
  std::string hash;         // jamflow::scene_hash of the canonical scene
  std::string family_hash;  // jamflow::family_hash (jobs sharing a preparation)
  std::string scene_json;   // canonical scene text
  JobState state = JobState::queued;
  int priority = 0;  // the highest priority of the sweeps that need it
  int attempts = 0;  // claims that counted (a release does not count)
  int max_attempts = 3;
  std::string owner;  // worker id text of the lease holder; empty when none
  std::optional<double> lease_expires_at;
  bool stop_requested = false;  // cancelled while running: the next heartbeat stops it
  std::string progress_json;    // last heartbeat's progress ("{}" before any)
  std::string result_json;      // empty until done (or failed with a result: unstable)
  std::string last_error;
  double created_at = 0.0;
  double updated_at = 0.0;
  // The physics version named by the job's identity; nullopt for a job made before physics
  // versions existed (store schema 1: "pre-versioning").
  std::optional<int> physics_version;
  // The physics version that computed the stored result (its provenance); nullopt without a
  // result or for a pre-versioning result.
  std::optional<int> result_physics_version;
};

// One job of a sweep as the jobs listing shows it: scene coordinates, state, attempts, and the
// few result fields a status table needs (the result's own values; nothing recomputed).
struct SweepJobRow {
  std::int64_t id = 0;
  JobState state = JobState::queued;
  double phi0 = 0.0, H = 0.0, f = 0.0;  // as requested (the scene)
  std::optional<std::int64_t> seed;     // the scene's seed, when it has one
  int attempts = 0;
  int max_attempts = 0;
  std::string status;              // the result's "status" (flowing, jammed, unstable); empty without a result
  std::optional<double> Q, Q_err;  // the result's, when numbers
  std::string last_error;          // why it failed (or why its last attempt did); empty when none
  std::string unstable_quantity;   // the result's unstable.quantity (e.g. overlap_fraction); empty when none
};

struct JobEvent {
  std::int64_t id = 0;
  double at = 0.0;
  std::string from_state;  // empty for the creation event and notes
  std::string to_state;    // empty for notes that change nothing
  std::string reason;
  std::string worker;  // worker id text; empty for events made by the server
};

struct JobDetail {
  JobInfo job;
  std::vector<JobEvent> events;  // oldest first
  std::vector<std::int64_t> sweep_ids;
};

struct CancelResult {
  std::int64_t cancelled = 0;  // queued jobs no other live sweep needs, now cancelled
  std::int64_t stopping = 0;   // running jobs marked: their next heartbeat says stop
  std::int64_t kept = 0;  // queued or running jobs still needed by another live sweep (finished ones count nowhere)
};

// ---- the worker's side ----

// What a claim hands the worker. Every later write for this job is fenced on `token`.
struct Lease {
  std::int64_t job_id = 0;
  std::string token;  // random, unique per claim
  double expires_at = 0.0;
  std::string hash;
  std::string family_hash;
  std::string scene_json;
  int attempt = 0;            // 1 for the first counted claim
  int max_attempts = 0;       // a retryable failure of attempt max_attempts fails the job
  std::string progress_json;  // progress of the previous attempt ("{}" when none)
};

enum class HeartbeatVerdict {
  proceed,     // keep going; the lease was extended
  lease_lost,  // the token no longer holds the job (expired and taken, or finished): stop, write nothing
  cancelled,   // the job was cancelled: stop; the job is now cancelled and the lease dropped
};

// Outcome of complete / fail / release: applied, or refused because the lease was lost.
enum class WriteOutcome { applied, lease_lost };

// A family's shared preparation (same scene except f, stop rule and max_time).
struct FamilyInfo {
  std::string family_hash;
  std::string family_text;
  double phi0 = 0.0;  // requested phi0 and H, from the scene, for Pi(phi0) tables
  double H = 0.0;
  std::string prepared_path;     // empty until a worker stored the prepared checkpoint
  std::string preparing_worker;  // who holds the preparation lock now; empty when none
  std::optional<double> preparing_until;
  // Pi(phi0): plate pressure of the FIRE-relaxed state at f = 0 (result field
  // relaxed.plate_pressure), recorded from the first result of the family.
  std::optional<double> relaxed_plate_pressure;
  std::optional<std::int64_t> preparation_particle_steps;  // particle-steps the preparation took
};

enum class PreparationClaim {
  ready,  // the prepared checkpoint exists (FamilyInfo::prepared_path); use it
  yours,  // you hold the lock: prepare, then finish_preparation (or abandon_preparation)
  busy,   // another worker prepares it now; wait and ask again (or prepare from scratch)
};

struct WorkerInfo {
  std::int64_t id = 0;
  std::string host;
  std::int64_t pid = 0;
  double started_at = 0.0;
  double last_seen = 0.0;
  std::optional<double> stopped_at;
};

struct Metrics {
  StateCounts jobs;
  std::int64_t sweeps = 0;
  std::int64_t workers_alive = 0;  // not stopped and seen within the window
  std::int64_t families_prepared = 0;
  double particle_steps_per_s = 0.0;  // sum of the running jobs' last heartbeat rates
};

class JobStore {
 public:
  // Opens (creating if needed) the database, applies pending migrations (PRAGMA user_version),
  // and sets WAL, busy_timeout and foreign_keys. Throws StoreError.
  // read_connections: idle read-only connections kept for the read methods (more open on
  // demand while more threads read at once); 0 sends reads through the writer's connection,
  // serialised with the writes. std::invalid_argument outside [0, k_read_connections_max].
  static constexpr int k_read_connections_max = 1024;
  static JobStore open(const std::string& path, int busy_timeout_ms = 10000, int read_connections = 8);
  ~JobStore();
  JobStore(JobStore&&) noexcept;
  JobStore& operator=(JobStore&&) noexcept;
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // The schema version this build writes (PRAGMA user_version after open).
  static int schema_version();
  // "ok" or SQLite's list of defects (PRAGMA integrity_check).
  std::string integrity_check();
  // "ok" or SQLite's list of defects (PRAGMA quick_check: integrity_check without the index
  // cross-checks, linear in the file size).
  std::string quick_check();

  // ---- server side ----
  // Creates the sweep and creates or links one job per distinct scene. A refused submission
  // changes nothing that can be claimed or seen in a sweep:
  // - up to k_submit_chunk distinct scenes: one transaction, all or nothing;
  // - more: the new jobs are written first, in transactions of at most k_submit_chunk scenes with
  //   the store's lock released between them (so health checks and claims get in during a
  //   10,000-job submission), as 'cancelled' jobs in no sweep, which no worker claims; then one
  //   transaction writes the sweep row, its links, queues the new jobs, requeues or raises the
  //   existing ones and adds every history event, so a sweep is either absent or whole. When a
  //   later step fails (a disk that fills), the jobs it created are deleted, or, where even that
  //   fails, left cancelled and unlinked and deleted by the next submission.
  // Refusals (invalid scenes, a hash collision, QueueFull) come before anything is written.
  SubmitResult submit_sweep(const SweepSubmission& submission);
  static constexpr std::size_t k_submit_chunk = 1000;
  std::vector<SweepInfo> list_sweeps();  // newest first; one query, linear in the store
  // The sweeps whose parent_id is parent_id, newest first (through an index: not a scan of
  // every sweep).
  std::vector<SweepInfo> list_child_sweeps(std::int64_t parent_id);
  std::optional<SweepInfo> get_sweep(std::int64_t sweep_id);
  std::vector<JobInfo> sweep_jobs(std::int64_t sweep_id);  // by job id; empty for an unknown sweep
  std::optional<JobDetail> get_job(std::int64_t job_id);
  // The jobs of a sweep and of its child sweeps (those whose parent_id is sweep_id), each job once, by
  // job id. Only the given states when `states` is not empty. Empty for an unknown sweep.
  std::vector<SweepJobRow> list_sweep_jobs(std::int64_t sweep_id, const std::vector<JobState>& states = {});
  // The particle-steps the done jobs of the same group (the sweep and its fc_search children,
  // each job once) computed: each job's own after its family's preparation, plus each family's
  // preparation once (FamilyInfo::preparation_particle_steps; every job's result counts the
  // preparation it started from, which a worker computes once per family). A family whose
  // preparation was never published counts in full for each job. 0 for an unknown sweep.
  std::int64_t computed_particle_steps(std::int64_t sweep_id);
  // computed_particle_steps of every sweep (each as the root of its group), in one query.
  std::map<std::int64_t, std::int64_t> computed_particle_steps_of_every_sweep();
  // Marks the sweep cancelled; cancels its queued jobs that no other live (not cancelled)
  // sweep links; marks such running jobs stop_requested. nullopt for an unknown sweep.
  // Cancelling twice is harmless (the second call finds nothing left to cancel).
  std::optional<CancelResult> cancel_sweep(std::int64_t sweep_id);
  Metrics metrics(double alive_within_s = 60.0);

  // Equal to an earlier stamp only if no transaction changed the database since: neither a
  // write of this store (its connection's total changes) nor a commit of any other connection
  // or process (PRAGMA data_version). Reads no table; takes the writer's lock briefly.
  struct ChangeStamp {
    std::int64_t others = 0, own = 0;
    bool operator==(const ChangeStamp&) const = default;
  };
  ChangeStamp change_stamp();
  // Read method calls (list_*, get_*, sweep_jobs, metrics, ...) made on this store so far: a
  // count for tests and benches of how many queries a route or a pass costs.
  std::int64_t read_count() const;
  std::vector<WorkerInfo> list_workers();
  std::optional<FamilyInfo> get_family(const std::string& family_hash);
  std::vector<FamilyInfo> list_families();

  // ---- worker side ----
  std::int64_t register_worker(const std::string& host, std::int64_t pid);
  // True when worker_id was registered (register_worker); the lease API checks it before a
  // claim, whose owner column must name a registered worker.
  bool has_worker(std::int64_t worker_id);
  void worker_heartbeat(std::int64_t worker_id);
  void worker_stopped(std::int64_t worker_id);

  // First returns expired leases to the queue (an attempt was spent: past max_attempts the job
  // fails with "lease expired" as its error). Then atomically takes the queued job with the
  // highest priority (then oldest) whose physics version is this build's k_physics_version
  // (or unversioned: pre-versioning), sets owner, a new lease token and expiry, counts an
  // attempt. nullopt when nothing is queued for it.
  std::optional<Lease> claim(std::int64_t worker_id, double lease_seconds);
  // The lease `token` holds on the running job (for fenced uploads of its states); nullopt when
  // it holds nothing any more. The token and expiry are the current ones.
  std::optional<Lease> held_lease(std::int64_t job_id, const std::string& token);
  // Stores progress and extends the lease by lease_seconds from now, if `token` still holds it.
  HeartbeatVerdict heartbeat(std::int64_t job_id, const std::string& token, const std::string& progress_json,
                             double lease_seconds);
  // Stores the result. A result whose "status" is "unstable" fails the job at once (no retry)
  // with the result's "reason" as its error; any other result makes it done, and its
  // relaxed.plate_pressure, when present, is recorded as the family's Pi(phi0).
  WriteOutcome complete(std::int64_t job_id, const std::string& token, const std::string& result_json);
  // An attempt failed. retryable: back to queued unless attempts reached max_attempts (then
  // failed); not retryable: failed at once.
  WriteOutcome fail(std::int64_t job_id, const std::string& token, const std::string& error, bool retryable);
  // Back to queued without counting the attempt (shutdown); progress is kept.
  WriteOutcome release(std::int64_t job_id, const std::string& token, const std::string& reason);
  // Appends an event to the job's history that changes no state (e.g. "damaged checkpoint,
  // restarting from scratch"); fenced like every worker write.
  WriteOutcome note(std::int64_t job_id, const std::string& token, const std::string& reason);

  // Shared preparation lock for a family (created on first ask from the scene text). The lock
  // lasts lock_seconds; renew it by asking again while holding it (returns yours).
  PreparationClaim claim_preparation(const std::string& family_hash, const std::string& scene_json,
                                     std::int64_t worker_id, double lock_seconds);
  // Records the prepared checkpoint's path and what preparing cost, and releases the lock, when
  // worker_id holds the family's lock (claim_preparation answered yours, not expired) and no
  // prepared state is recorded yet; false, and nothing changed, otherwise.
  bool finish_preparation(const std::string& family_hash, std::int64_t worker_id, const std::string& prepared_path,
                          std::int64_t preparation_particle_steps);
  // Releases the lock without a checkpoint (preparation failed or was interrupted).
  void abandon_preparation(const std::string& family_hash, std::int64_t worker_id);
  // Forgets a prepared checkpoint found damaged, so the next asker prepares again.
  void forget_prepared(const std::string& family_hash);

 private:
  struct Impl;
  explicit JobStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> m_impl;
};

}  // namespace jamflow::store
