// JobQueue over the SQLite job store; a busy database becomes QueueUnavailable.
#include "sqlite_queue.hpp"

#include <filesystem>
#include <stdexcept>
#include <utility>

#include "jamflow/common/file_io.hpp"
#include "jamflow/store/job_store.hpp"

namespace jamflow::worker {

namespace {

using store::JobStore;
using store::StoreError;

LeaseVerdict verdict_of(store::HeartbeatVerdict verdict) {
  switch (verdict) {
    case store::HeartbeatVerdict::proceed: return LeaseVerdict::proceed;
    case store::HeartbeatVerdict::lease_lost: return LeaseVerdict::lease_lost;
    case store::HeartbeatVerdict::cancelled: return LeaseVerdict::cancelled;
  }
  return LeaseVerdict::lease_lost;
}

WriteVerdict verdict_of(store::WriteOutcome outcome) {
  return outcome == store::WriteOutcome::applied ? WriteVerdict::applied : WriteVerdict::lease_lost;
}

// Runs a store call; a busy database is the queue being unavailable for now.
template <class Call> auto retryable(Call call) -> decltype(call()) {
  try {
    return call();
  } catch (const StoreError& error) {
    if (error.busy()) throw QueueUnavailable(std::string("the job database is busy: ") + error.what());
    throw;
  }
}

// Only a regular file is a state; anything else at the path (a directory, a device) is none.
std::optional<Bytes> read_if_present(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return std::nullopt;
  try {
    return common::read_file_bytes(path);
  } catch (const std::exception&) {  // removed between the check and the read, or unreadable
    return std::nullopt;
  }
}

class SqliteQueue final : public JobQueue {
 public:
  SqliteQueue(JobStore store, std::string db_path, std::string data_dir, common::FileIdentity identity)
      : m_store(std::move(store)), m_db_path(std::move(db_path)), m_data_dir(std::move(data_dir)),
        m_identity(std::move(identity)) {}

  std::string describe() const override { return "sqlite:" + m_db_path + " (data in " + m_data_dir + ")"; }

  std::int64_t register_worker(const std::string& host, std::int64_t pid) override {
    return retryable([&] { return m_store.register_worker(host, pid); });
  }
  void worker_alive(std::int64_t worker_id) override {
    retryable([&] { m_store.worker_heartbeat(worker_id); });
  }
  void worker_stopped(std::int64_t worker_id) override {
    retryable([&] { m_store.worker_stopped(worker_id); });
  }
  QueueBacklog backlog() override {
    const store::Metrics metrics = retryable([&] { return m_store.metrics(); });
    return {metrics.jobs.queued, metrics.jobs.running};
  }

  std::optional<JobLease> claim(std::int64_t worker_id, double lease_seconds) override {
    if (auto changed = m_identity.changed()) throw QueueGone(*changed);
    const std::optional<store::Lease> lease = retryable([&] { return m_store.claim(worker_id, lease_seconds); });
    if (!lease) return std::nullopt;
    return JobLease{lease->job_id,      lease->token,      lease->expires_at, lease->hash,
                    lease->family_hash, lease->scene_json, lease->attempt,    lease->max_attempts};
  }
  LeaseVerdict heartbeat(const JobLease& lease, const std::string& progress_json, double lease_seconds) override {
    return verdict_of(
        retryable([&] { return m_store.heartbeat(lease.job_id, lease.token, progress_json, lease_seconds); }));
  }
  WriteVerdict complete(const JobLease& lease, const std::string& result_json) override {
    return verdict_of(retryable([&] { return m_store.complete(lease.job_id, lease.token, result_json); }));
  }
  WriteVerdict fail(const JobLease& lease, const std::string& error, bool retryable_error) override {
    return verdict_of(retryable([&] { return m_store.fail(lease.job_id, lease.token, error, retryable_error); }));
  }
  WriteVerdict release(const JobLease& lease, const std::string& reason) override {
    return verdict_of(retryable([&] { return m_store.release(lease.job_id, lease.token, reason); }));
  }
  WriteVerdict note(const JobLease& lease, const std::string& reason) override {
    return verdict_of(retryable([&] { return m_store.note(lease.job_id, lease.token, reason); }));
  }

  std::optional<Bytes> fetch_checkpoint(const JobLease& lease) override {
    return read_if_present(checkpoint_path(lease));
  }
  void store_checkpoint(const JobLease& lease, const Bytes& bytes) override {
    common::write_file_atomically(checkpoint_path(lease), bytes);
  }
  void drop_checkpoint(const JobLease& lease) override {
    std::error_code ignored;
    std::filesystem::remove(checkpoint_path(lease), ignored);
  }

  PreparationTurn claim_preparation(const JobLease& lease, std::int64_t worker_id, double lock_seconds) override {
    const store::PreparationClaim claim = retryable(
        [&] { return m_store.claim_preparation(lease.family_hash, lease.scene_json, worker_id, lock_seconds); });
    switch (claim) {
      case store::PreparationClaim::ready: return PreparationTurn::ready;
      case store::PreparationClaim::yours: return PreparationTurn::yours;
      case store::PreparationClaim::busy: return PreparationTurn::busy;
    }
    return PreparationTurn::busy;
  }
  std::optional<Bytes> fetch_prepared(const JobLease& lease) override { return read_if_present(prepared_path(lease)); }
  void store_prepared(const JobLease& lease, std::int64_t worker_id, const Bytes& bytes,
                      std::int64_t preparation_particle_steps) override {
    const std::string path = prepared_path(lease);
    common::write_file_atomically(path, bytes);
    retryable([&] { m_store.finish_preparation(lease.family_hash, worker_id, path, preparation_particle_steps); });
  }
  void abandon_preparation(const JobLease& lease, std::int64_t worker_id) override {
    retryable([&] { m_store.abandon_preparation(lease.family_hash, worker_id); });
  }
  void forget_prepared(const JobLease& lease) override {
    retryable([&] { m_store.forget_prepared(lease.family_hash); });
    std::error_code ignored;
    std::filesystem::remove(prepared_path(lease), ignored);
  }

 private:
  std::string checkpoint_path(const JobLease& lease) const {
    return (std::filesystem::path(m_data_dir) / (lease.hash + ".ckpt")).string();
  }
  std::string prepared_path(const JobLease& lease) const {
    return (std::filesystem::path(m_data_dir) / ("prepared-" + lease.family_hash + ".ckpt")).string();
  }

  JobStore m_store;
  std::string m_db_path;
  std::string m_data_dir;
  common::FileIdentity m_identity;  // the file the supervisor opened
};

}  // namespace

SqliteQueueSource::SqliteQueueSource(std::string db_path, std::string data_dir, DatabaseCreation creation)
    : m_db_path(std::move(db_path)), m_data_dir(std::move(data_dir)) {
  std::error_code ec;
  if (creation == DatabaseCreation::never && !std::filesystem::exists(m_db_path, ec)) {
    throw std::runtime_error("no job database at '" + m_db_path +
                             "' (a mistyped --db?): jamflow-server creates it; pass --create to create it here");
  }
  std::filesystem::create_directories(m_data_dir);
  JobStore::open(m_db_path);  // creates (when allowed) and migrates once
  m_identity.emplace(m_db_path);
}

std::unique_ptr<JobQueue> SqliteQueueSource::open() const {
  if (auto changed = m_identity->changed()) throw QueueGone(*changed);
  return std::make_unique<SqliteQueue>(JobStore::open(m_db_path), m_db_path, m_data_dir, *m_identity);
}

}  // namespace jamflow::worker
