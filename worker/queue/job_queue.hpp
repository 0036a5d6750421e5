// The worker's view of the job queue: one interface, two implementations (the local SQLite
// store, sqlite_queue.hpp; the server's lease API over HTTP, http_queue.hpp). The worker loop
// (work_command.cpp) holds a JobQueue& and never learns which one it has.
//
// Every write about a job is fenced on the lease token a claim returned: once the token no
// longer holds the job (the lease expired and another worker took it, or the job finished
// elsewhere) the write is refused (lease_lost) and changes nothing.
//
// States (checkpoints of a job, prepared states of a family) travel as bytes: the local store
// keeps them as files in its data folder, the HTTP queue uploads and downloads them with a
// content hash the receiving side checks.
//
// Failures: a queue that cannot answer now (database busy, server unreachable) throws
// QueueUnavailable; the worker keeps computing and asks again later. A queue that is gone for
// good (the local database file deleted or replaced under the worker) throws QueueGone: the
// worker stops taking jobs. Any other exception is an error of the queue itself.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace jamflow::worker {

using Bytes = std::vector<unsigned char>;

// The queue cannot answer now; retrying later is right (busy database, server unreachable,
// a 5xx from the server).
class QueueUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The queue this worker started on is no longer there (its database file was deleted or
// replaced by another file): retrying would serve a database nobody reads. Stop claiming.
class QueueGone : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a claim hands the worker.
struct JobLease {
  std::int64_t job_id = 0;
  std::string token;        // fences every later write about this job
  double expires_at = 0.0;  // wall-clock seconds since the epoch
  std::string hash;         // the job's scene hash
  std::string family_hash;  // jobs sharing one preparation
  std::string scene_json;   // canonical scene text
  int attempt = 0;          // 1 for the first counted claim
  int max_attempts = 0;     // the job fails on a retryable error of this attempt; 0: not told
};

enum class LeaseVerdict {
  proceed,     // keep going; the lease was extended
  lease_lost,  // the token no longer holds the job: stop, write nothing
  cancelled,   // the job was cancelled: stop
};

// complete / fail / release / note: applied, or refused because the lease was lost.
enum class WriteVerdict { applied, lease_lost };

enum class PreparationTurn {
  ready,  // the family's prepared state exists: fetch_prepared
  yours,  // you hold the family's lock: prepare, then store_prepared (or abandon_preparation)
  busy,   // another worker prepares it now: wait and ask again
};

// Jobs left that a worker could still get: queued now, or running (their worker may die).
struct QueueBacklog {
  std::int64_t queued = 0;
  std::int64_t running = 0;
};

class JobQueue {
 public:
  virtual ~JobQueue() = default;

  // Where this queue lives, for log lines ("sqlite:/path", "http://host:port").
  virtual std::string describe() const = 0;

  // ---- the worker itself ----
  virtual std::int64_t register_worker(const std::string& host, std::int64_t pid) = 0;
  virtual void worker_alive(std::int64_t worker_id) = 0;
  virtual void worker_stopped(std::int64_t worker_id) = 0;
  virtual QueueBacklog backlog() = 0;

  // ---- one job ----
  // The highest-priority queued job, leased for lease_seconds; nullopt when none is queued.
  virtual std::optional<JobLease> claim(std::int64_t worker_id, double lease_seconds) = 0;
  // Stores progress (JSON text) and extends the lease by lease_seconds from now.
  virtual LeaseVerdict heartbeat(const JobLease& lease, const std::string& progress_json, double lease_seconds) = 0;
  // The result (JSON text). Safe to repeat: a repeat after an applied completion changes nothing.
  virtual WriteVerdict complete(const JobLease& lease, const std::string& result_json) = 0;
  // retryable: back to queued while attempts remain; otherwise failed at once.
  virtual WriteVerdict fail(const JobLease& lease, const std::string& error, bool retryable) = 0;
  // Back to queued without spending the attempt (shutdown, walltime).
  virtual WriteVerdict release(const JobLease& lease, const std::string& reason) = 0;
  // An event in the job's history that changes no state.
  virtual WriteVerdict note(const JobLease& lease, const std::string& reason) = 0;

  // ---- the job's checkpoint (resume on any node) ----
  virtual std::optional<Bytes> fetch_checkpoint(const JobLease& lease) = 0;
  virtual void store_checkpoint(const JobLease& lease, const Bytes& bytes) = 0;
  virtual void drop_checkpoint(const JobLease& lease) = 0;

  // ---- the family's shared preparation ----
  // Asks for the family's lock (renews it when held by this worker).
  virtual PreparationTurn claim_preparation(const JobLease& lease, std::int64_t worker_id, double lock_seconds) = 0;
  virtual std::optional<Bytes> fetch_prepared(const JobLease& lease) = 0;
  // Publishes the prepared state and releases the lock. QueueUnavailable also when the queue
  // refuses it because this worker no longer holds the family's lock (or a state is published
  // already): nothing is published, and the job goes on from its own preparation.
  virtual void store_prepared(const JobLease& lease, std::int64_t worker_id, const Bytes& bytes,
                              std::int64_t preparation_particle_steps) = 0;
  virtual void abandon_preparation(const JobLease& lease, std::int64_t worker_id) = 0;
  // The prepared state was found damaged: forget it so that the next asker prepares again.
  virtual void forget_prepared(const JobLease& lease) = 0;
};

}  // namespace jamflow::worker
