// The job store's queries: migrations, submission with dedupe, leases, fencing, families.
#include "jamflow/store/job_store.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "queue_sql.hpp"
#include "reader_pool.hpp"
#include "sqlite_handle.hpp"

namespace jamflow::store {

using detail::Database;
using detail::ReaderPool;
using detail::Statement;
using detail::Transaction;
using nlohmann::json;

namespace {

constexpr int k_priority_max = 1000;
constexpr int k_max_attempts_max = 100;

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A lease token: 128 random bits as hex. Uniqueness, not secrecy, is what fencing needs.
std::string new_token() {
  static thread_local std::mt19937_64 generator([] {
    std::random_device device;
    std::seed_seq seed{device(), device(), device(), device(),
                       static_cast<unsigned>(std::chrono::steady_clock::now().time_since_epoch().count())};
    return std::mt19937_64(seed);
  }());
  char text[33];
  std::snprintf(text, sizeof text, "%016llx%016llx", static_cast<unsigned long long>(generator()),
                static_cast<unsigned long long>(generator()));
  return text;
}

struct Migration {
  int version;
  std::string sql;
};

// Splits the embedded schema at its "-- migration N" lines.
std::vector<Migration> migrations() {
  std::vector<Migration> out;
  std::istringstream in(detail::k_queue_sql);
  std::string line;
  const std::string marker = "-- migration ";
  while (std::getline(in, line)) {
    if (line.rfind(marker, 0) == 0) {
      out.push_back({std::stoi(line.substr(marker.size())), ""});
    } else if (!out.empty()) {
      out.back().sql += line + "\n";
    }
  }
  return out;
}

int user_version(Database& db) {
  Statement statement = db.prepare("PRAGMA user_version");
  statement.step();
  return static_cast<int>(statement.int64(0));
}

void apply_migrations(Database& db) {
  const std::vector<Migration> all = migrations();
  const int newest = all.empty() ? 0 : all.back().version;
  if (user_version(db) > newest) {
    throw StoreError("the job database has schema version " + std::to_string(user_version(db)) +
                     ", newer than this build's " + std::to_string(newest) + "; use a newer jamflow");
  }
  for (const Migration& migration : all) {
    // Re-read inside the write lock: another process may have migrated meanwhile.
    Transaction transaction(db, Transaction::Mode::immediate);
    if (user_version(db) >= migration.version) continue;
    db.exec(migration.sql);
    db.exec("PRAGMA user_version = " + std::to_string(migration.version));
    transaction.commit();
  }
}

const char* const k_job_columns =
    "j.id, j.hash, j.family_hash, j.scene_json, j.state, j.priority, j.attempts, j.max_attempts, "
    "j.owner, j.lease_expires_at, j.stop_requested, j.progress_json, r.result_json, j.last_error, "
    "j.created_at, j.updated_at, j.physics_version, r.physics_version";

JobInfo read_job(const Statement& row) {
  JobInfo job;
  job.id = row.int64(0);
  job.hash = row.text(1);
  job.family_hash = row.text(2);
  job.scene_json = row.text(3);
  job.state = parse_job_state(row.text(4)).value_or(JobState::failed);
  job.priority = static_cast<int>(row.int64(5));
  job.attempts = static_cast<int>(row.int64(6));
  job.max_attempts = static_cast<int>(row.int64(7));
  job.owner = row.is_null(8) ? std::string() : std::to_string(row.int64(8));
  job.lease_expires_at = row.optional_real(9);
  job.stop_requested = row.int64(10) != 0;
  job.progress_json = row.text(11);
  job.result_json = row.text(12);
  job.last_error = row.text(13);
  job.created_at = row.real(14);
  job.updated_at = row.real(15);
  if (const auto version = row.optional_int64(16)) job.physics_version = static_cast<int>(*version);
  if (const auto version = row.optional_int64(17)) job.result_physics_version = static_cast<int>(*version);
  return job;
}

void add_event(Database& db, std::int64_t job_id, const char* from_state, const char* to_state,
               const std::string& reason, std::optional<std::int64_t> worker_id) {
  Statement insert = db.prepare(
      "INSERT INTO job_events (job_id, at, from_state, to_state, reason, worker_id) VALUES (?, ?, ?, ?, ?, ?)");
  insert.bind(1, job_id).bind(2, now_seconds());
  if (from_state)
    insert.bind(3, from_state);
  else
    insert.bind_null(3);
  if (to_state)
    insert.bind(4, to_state);
  else
    insert.bind_null(4);
  insert.bind(5, reason).bind(6, worker_id);
  insert.run();
}

// The running job's row when `token` still holds its lease.
struct HeldJob {
  std::int64_t owner = 0;
  int attempts = 0;
  int max_attempts = 0;
  bool stop_requested = false;
  std::string family_hash;
};

std::optional<HeldJob> held_job(Database& db, std::int64_t job_id, const std::string& token) {
  Statement select = db.prepare("SELECT owner, attempts, max_attempts, stop_requested, family_hash FROM jobs "
                                "WHERE id = ? AND state = 'running' AND lease_token = ?");
  select.bind_all(job_id, token);
  if (!select.step()) return std::nullopt;
  return HeldJob{select.is_null(0) ? 0 : select.int64(0), static_cast<int>(select.int64(1)),
                 static_cast<int>(select.int64(2)), select.int64(3) != 0, select.text(4)};
}

// Ends the lease and moves the job to `state`.
void leave_running(Database& db, std::int64_t job_id, const char* state, int attempts, const std::string* last_error) {
  Statement update = db.prepare(
      "UPDATE jobs SET state = ?, owner = NULL, lease_token = NULL, lease_expires_at = NULL, stop_requested = 0, "
      "attempts = ?, last_error = COALESCE(?, last_error), updated_at = ? WHERE id = ?");
  update.bind(1, state).bind(2, attempts);
  if (last_error)
    update.bind(3, *last_error);
  else
    update.bind_null(3);
  update.bind(4, now_seconds()).bind(5, job_id);
  update.run();
}

void ensure_family(Database& db, const Scene& scene) {
  Statement insert = db.prepare(
      "INSERT OR IGNORE INTO families (family_hash, family_text, phi0, H, created_at) VALUES (?, ?, ?, ?, ?)");
  insert.bind_all(family_hash(scene), family_text(scene), scene.phi0, scene.H, now_seconds());
  insert.run();
}

std::int64_t requeue_expired_locked(Database& db) {
  struct Expired {
    std::int64_t id, owner;
    int attempts, max_attempts;
    bool stop_requested;
  };
  std::vector<Expired> expired;
  {
    Statement select = db.prepare("SELECT id, owner, attempts, max_attempts, stop_requested FROM jobs "
                                  "WHERE state = 'running' AND lease_expires_at < ?");
    select.bind(1, now_seconds());
    while (select.step()) {
      expired.push_back({select.int64(0), select.is_null(1) ? 0 : select.int64(1), static_cast<int>(select.int64(2)),
                         static_cast<int>(select.int64(3)), select.int64(4) != 0});
    }
  }
  for (const Expired& job : expired) {
    const std::string owner = std::to_string(job.owner);
    if (job.stop_requested) {
      leave_running(db, job.id, "cancelled", job.attempts, nullptr);
      add_event(db, job.id, "running", "cancelled", "lease of worker " + owner + " expired after cancellation",
                job.owner);
    } else if (job.attempts >= job.max_attempts) {
      const std::string error = "lease of worker " + owner + " expired on attempt " + std::to_string(job.attempts) +
                                " of " + std::to_string(job.max_attempts) + " (worker died or hung)";
      leave_running(db, job.id, "failed", job.attempts, &error);
      add_event(db, job.id, "running", "failed", error, job.owner);
    } else {
      const std::string error = "lease of worker " + owner + " expired (worker died or hung)";
      leave_running(db, job.id, "queued", job.attempts, &error);
      add_event(db, job.id, "running", "queued", error, job.owner);
    }
  }
  return static_cast<std::int64_t>(expired.size());
}

FamilyInfo read_family(const Statement& row) {
  FamilyInfo family;
  family.family_hash = row.text(0);
  family.family_text = row.text(1);
  family.phi0 = row.real(2);
  family.H = row.real(3);
  family.prepared_path = row.text(4);
  family.preparing_worker = row.is_null(5) ? std::string() : std::to_string(row.int64(5));
  family.preparing_until = row.optional_real(6);
  family.relaxed_plate_pressure = row.optional_real(7);
  family.preparation_particle_steps = row.optional_int64(8);
  return family;
}

const char* const k_family_columns =
    "family_hash, family_text, phi0, H, prepared_path, preparing_worker, preparing_until, relaxed_plate_pressure, "
    "preparation_particle_steps";

const std::string k_sweep_query =
    "SELECT s.id, s.name, s.request_json, s.priority, s.created_at, s.cancelled_at, "
    "COALESCE(SUM(j.state = 'queued'), 0), COALESCE(SUM(j.state = 'running'), 0), "
    "COALESCE(SUM(j.state = 'done'), 0), COALESCE(SUM(j.state = 'failed'), 0), "
    "COALESCE(SUM(j.state = 'cancelled'), 0), "
    "COALESCE(SUM(CASE WHEN j.state = 'done' THEN j.particle_steps END), 0), "
    "COALESCE(SUM(CASE WHEN j.state = 'running' AND json_valid(j.progress_json) AND "
    "json_type(j.progress_json, '$.particle_steps_per_s') IN ('integer', 'real') "
    "THEN json_extract(j.progress_json, '$.particle_steps_per_s') END), 0), s.parent_id"
    ", COALESCE(MAX((SELECT MAX(e.id) FROM job_events e WHERE e.job_id = j.id)), 0) "
    "FROM sweeps s LEFT JOIN sweep_jobs sj ON sj.sweep_id = s.id LEFT JOIN jobs j ON j.id = sj.job_id ";

SweepInfo read_sweep(const Statement& row) {
  SweepInfo sweep;
  sweep.id = row.int64(0);
  sweep.name = row.text(1);
  sweep.request_json = row.text(2);
  sweep.priority = static_cast<int>(row.int64(3));
  sweep.created_at = row.real(4);
  sweep.cancelled_at = row.optional_real(5);
  sweep.counts.queued = row.int64(6);
  sweep.counts.running = row.int64(7);
  sweep.counts.done = row.int64(8);
  sweep.counts.failed = row.int64(9);
  sweep.counts.cancelled = row.int64(10);
  sweep.particle_steps_done = row.int64(11);
  sweep.particle_steps_per_s = row.real(12);
  sweep.parent_id = row.optional_int64(13);
  sweep.last_event_id = row.int64(14);
  return sweep;
}

// The device and inode of the file the writer connection has open, for the reader pool: taken
// from the path, checked against the connection (the path still names the file it opened).
common::FileIdentity pin_writers_file(const std::string& path, const Database& writer) {
  std::optional<common::FileIdentity> pinned;
  try {
    pinned.emplace(path);
  } catch (const std::runtime_error& error) {  // ":memory:", "": no file another connection could open
    throw StoreError("read_connections > 0 needs a database file that other connections can open, and '" + path +
                     "' is none (" + error.what() + "); open it with read_connections 0");
  }
  if (writer.file_has_moved()) {
    throw StoreError("the job database '" + path + "' was replaced or deleted while it was being opened");
  }
  return *pinned;
}

}  // namespace

const char* job_state_name(JobState state) {
  switch (state) {
    case JobState::queued: return "queued";
    case JobState::running: return "running";
    case JobState::done: return "done";
    case JobState::failed: return "failed";
    case JobState::cancelled: return "cancelled";
  }
  return "failed";
}

std::optional<JobState> parse_job_state(std::string_view name) {
  for (JobState state : {JobState::queued, JobState::running, JobState::done, JobState::failed, JobState::cancelled}) {
    if (name == job_state_name(state)) return state;
  }
  return std::nullopt;
}

struct JobStore::Impl {
  Impl(Database database, std::unique_ptr<ReaderPool> pool) : db(std::move(database)), readers(std::move(pool)) {}
  std::mutex mutex;                     // serialises the writer connection
  Database db;                          // every write, and every read when readers is null
  std::unique_ptr<ReaderPool> readers;  // declared after db: closed before it
  std::atomic<std::int64_t> reads{0};   // read method calls (read_count)
  // Jobs a failed multi-chunk submission created and could not delete (guarded by mutex).
  std::vector<std::int64_t> unlinked_jobs;

  // A read method's connection: a read-only one of its own from the pool (parallel with other
  // reads and with writes under WAL), or the writer's under the mutex when there is no pool.
  class Reading {
   public:
    // No pool, or the pool would not open a connection on another file than the writer's (the
    // database path was replaced or deleted): the writer's connection, the file this store opened.
    explicit Reading(Impl& impl) : m_borrowed(impl.readers ? impl.readers->borrow() : std::nullopt) {
      impl.reads.fetch_add(1, std::memory_order_relaxed);
      if (!m_borrowed) {
        m_lock = std::unique_lock(impl.mutex);
        m_writer = &impl.db;
      }
    }
    Database& db() { return m_borrowed ? m_borrowed->db() : *m_writer; }

   private:
    std::unique_lock<std::mutex> m_lock;
    std::optional<ReaderPool::Borrowed> m_borrowed;
    Database* m_writer = nullptr;
  };
};

JobStore::JobStore(std::unique_ptr<Impl> impl) : m_impl(std::move(impl)) {}
JobStore::~JobStore() = default;
JobStore::JobStore(JobStore&&) noexcept = default;
JobStore& JobStore::operator=(JobStore&&) noexcept = default;

JobStore JobStore::open(const std::string& path, int busy_timeout_ms, int read_connections) {
  if (read_connections < 0 || read_connections > k_read_connections_max) {
    throw std::invalid_argument("read_connections must be in [0, " + std::to_string(k_read_connections_max) +
                                "] (0: reads share the writer's connection), got " + std::to_string(read_connections));
  }
  Database db = Database::open(path, busy_timeout_ms);
  {
    Statement mode = db.prepare("PRAGMA journal_mode = WAL");
    if (!mode.step() || mode.text(0) != "wal") {
      throw StoreError("cannot switch '" + path + "' to WAL mode (is it on a network file system? use a local disk)");
    }
  }
  // NORMAL is safe in WAL mode: a power cut may lose the last commits, never corrupt the file;
  // a lost completion only means the job runs again from its checkpoint.
  db.exec("PRAGMA synchronous = NORMAL");
  db.exec("PRAGMA foreign_keys = ON");
  apply_migrations(db);
  // Opened after the writer made the file WAL and migrated it; each reader is opened on demand,
  // on the file the writer has open (pinned here: the path names it and the writer's file has
  // not moved since the writer opened it).
  std::unique_ptr<ReaderPool> readers;
  if (read_connections > 0) {
    readers = std::make_unique<ReaderPool>(path, pin_writers_file(path, db), busy_timeout_ms,
                                           static_cast<std::size_t>(read_connections));
  }
  return JobStore(std::make_unique<Impl>(std::move(db), std::move(readers)));
}

int JobStore::schema_version() {
  const std::vector<Migration> all = migrations();
  return all.empty() ? 0 : all.back().version;
}

std::string JobStore::quick_check() {
  std::lock_guard lock(m_impl->mutex);
  Statement check = m_impl->db.prepare("PRAGMA quick_check");
  std::string out;
  while (check.step()) {
    if (!out.empty()) out += "\n";
    out += check.text(0);
  }
  return out;
}

std::string JobStore::integrity_check() {
  Impl::Reading reading(*m_impl);
  Statement check = reading.db().prepare("PRAGMA integrity_check");
  std::string out;
  while (check.step()) {
    if (!out.empty()) out += "\n";
    out += check.text(0);
  }
  return out;
}

QueueFull::QueueFull(std::int64_t queued, std::int64_t adding, std::int64_t cap)
    : std::runtime_error("the queue holds " + std::to_string(queued) + " queued jobs and this sweep would add " +
                         std::to_string(adding) + ", past the cap of " + std::to_string(cap) +
                         " queued jobs (jamflow-server --max-queued-jobs); nothing was stored: retry when the "
                         "workers have drained the queue, or submit a smaller sweep"),
      m_queued(queued), m_adding(adding), m_cap(cap) {}

SubmitResult JobStore::submit_sweep(const SweepSubmission& submission) {
  if (submission.priority < 0 || submission.priority > k_priority_max) {
    throw std::invalid_argument("priority must be in [0, " + std::to_string(k_priority_max) + "], got " +
                                std::to_string(submission.priority));
  }
  if (submission.max_attempts < 1 || submission.max_attempts > k_max_attempts_max) {
    throw std::invalid_argument("max_attempts must be in [1, " + std::to_string(k_max_attempts_max) + "], got " +
                                std::to_string(submission.max_attempts));
  }
  if (submission.scenes.empty()) throw std::invalid_argument("a sweep needs at least one scene, got none");

  struct Prepared {
    Scene scene;
    std::string text, hash;
    std::size_t position = 0;  // first index in submission.scenes
    std::int64_t job_id = 0;   // filled by the write chunks
  };
  std::vector<Prepared> distinct;
  std::vector<std::size_t> distinct_of(submission.scenes.size());  // scenes[i] is distinct[distinct_of[i]]
  {
    std::map<std::string, std::size_t> index_of_hash;
    for (std::size_t i = 0; i < submission.scenes.size(); ++i) {
      try {
        Scene scene = parse_scene_text(submission.scenes[i]);
        std::string hash = scene_hash(scene);
        const auto [at, inserted] = index_of_hash.emplace(hash, distinct.size());
        if (inserted) distinct.push_back({scene, canonical_text(scene), std::move(hash), i, 0});
        distinct_of[i] = at->second;
      } catch (const SceneError& error) {
        const std::string field =
            "scenes[" + std::to_string(i) + "]" + (error.field().empty() ? "" : "." + error.field());
        throw SceneError(field, field + ": " + error.what());
      }
    }
  }
  const auto chunks = [&](auto&& body) {
    for (std::size_t begin = 0; begin < distinct.size(); begin += k_submit_chunk) {
      const std::size_t end = std::min(distinct.size(), begin + k_submit_chunk);
      body(begin, end);
      // The lock is free here. std::mutex is not fair: a thread that relocks at once usually wins
      // over one just woken, so pause long enough for waiting calls to get in (5 ms per 1000
      // scenes, 50 ms on a 10,000-job sweep).
      if (end < distinct.size()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  };

  // Pass 1, reads only: refuse a hash collision and a full queue before anything is written.
  std::int64_t adding = 0;  // jobs this sweep would queue
  chunks([&](std::size_t begin, std::size_t end) {
    std::lock_guard lock(m_impl->mutex);
    Database& db = m_impl->db;
    Transaction transaction(db, Transaction::Mode::deferred);
    for (std::size_t k = begin; k < end; ++k) {
      const Prepared& item = distinct[k];
      Statement select =
          db.prepare("SELECT j.id, j.state, r.status, j.scene_json FROM jobs j LEFT JOIN results r ON r.job_id = j.id "
                     "WHERE j.hash = ?");
      select.bind(1, item.hash);
      if (!select.step()) {
        ++adding;
        continue;
      }
      // A hash names the text; only the text is the identity.
      if (select.text(3) != item.text) {
        throw StoreError("scenes[" + std::to_string(item.position) + "] has the hash " + item.hash + " of job " +
                         std::to_string(select.int64(0)) +
                         " but another canonical text (a hash collision): " + item.text + " vs " + select.text(3) +
                         "; it is not reused, and cannot be stored until the hash changes");
      }
      const std::string state = select.text(1);
      if (state == "cancelled" || (state == "failed" && select.text(2) != "unstable")) ++adding;
    }
    transaction.commit();
  });
  if (submission.max_queued_jobs > 0) {
    std::lock_guard lock(m_impl->mutex);
    Statement count = m_impl->db.prepare("SELECT COUNT(*) FROM jobs WHERE state = 'queued'");
    count.step();
    const std::int64_t queued = count.int64(0);
    if (queued + adding > submission.max_queued_jobs) throw QueueFull(queued, adding, submission.max_queued_jobs);
  }

  // Pass 2, the new jobs, one transaction per chunk: written as 'cancelled' (what no worker
  // claims and what a later submission of the same scene queues again), so that a submission
  // that fails after them (a disk that fills) leaves nothing claimable. Pass 3 queues them with
  // the sweep. Jobs that exist already are left as they are until pass 3.
  struct PendingEvent {
    std::int64_t job_id;
    const char* from;
    const char* to;
    std::string why;  // completed with "by sweep N" / "needed by sweep N"
  };
  std::vector<bool> created(distinct.size(), false);  // distinct[k]'s job was inserted by pass 2
  const auto write_jobs = [&](Database& db, std::size_t begin, std::size_t end) {
    const double now = now_seconds();
    for (std::size_t k = begin; k < end; ++k) {
      Prepared& item = distinct[k];
      ensure_family(db, item.scene);
      Statement select = db.prepare("SELECT id, scene_json FROM jobs WHERE hash = ?");
      select.bind(1, item.hash);
      if (select.step()) {
        item.job_id = select.int64(0);
        if (select.text(1) != item.text) {  // stored between pass 1 and now
          throw StoreError("scenes[" + std::to_string(item.position) + "] has the hash " + item.hash +
                           " of another canonical text (a hash collision); it cannot be stored until the hash changes");
        }
        continue;
      }
      Statement insert_job = db.prepare(
          "INSERT INTO jobs (hash, family_hash, scene_json, state, priority, max_attempts, created_at, updated_at, "
          "physics_version) VALUES (?, ?, ?, 'cancelled', ?, ?, ?, ?, ?)");
      insert_job.bind_all(item.hash, family_hash(item.scene), item.text, submission.priority, submission.max_attempts,
                          now, now, item.scene.physics_version);
      insert_job.run();
      item.job_id = db.last_insert_rowid();
      created[k] = true;
    }
  };

  // Pass 3: the sweep, whole, in one transaction: the sweep row, the links, the new jobs queued,
  // the existing ones queued again (cancelled, or failed but not unstable) or their priority
  // raised and a pending cancellation withdrawn, and every history event.
  const auto write_sweep = [&](Database& db) {
    const double now = now_seconds();
    Statement insert_sweep =
        db.prepare("INSERT INTO sweeps (name, request_json, priority, created_at, parent_id) VALUES (?, ?, ?, ?, ?)");
    insert_sweep.bind_all(submission.name, submission.request_json, submission.priority, now, submission.parent_id);
    insert_sweep.run();
    SubmitResult out;
    out.sweep_id = db.last_insert_rowid();
    const std::string by_sweep = "sweep " + std::to_string(out.sweep_id);
    std::vector<PendingEvent> events;
    for (std::size_t k = 0; k < distinct.size(); ++k) {
      const Prepared& item = distinct[k];
      Statement select = db.prepare("SELECT j.state, j.stop_requested, r.status FROM jobs j "
                                    "LEFT JOIN results r ON r.job_id = j.id WHERE j.id = ?");
      select.bind(1, item.job_id);
      if (!select.step()) throw StoreError("job " + std::to_string(item.job_id) + " vanished during its submission");
      const std::string state = select.text(0);
      const bool stop_requested = select.int64(1) != 0;
      const bool unstable = select.text(2) == "unstable";
      if (created[k] && state == "cancelled") {
        Statement queue = db.prepare("UPDATE jobs SET state = 'queued', updated_at = ? WHERE id = ?");
        queue.bind_all(now, item.job_id);
        queue.run();
        events.push_back({item.job_id, nullptr, "queued", "created by "});
        continue;
      }
      if (!created[k]) ++out.reused;
      if (state == "cancelled" || (state == "failed" && !unstable)) {
        Statement requeue =
            db.prepare("UPDATE jobs SET state = 'queued', attempts = 0, max_attempts = ?, last_error = '', "
                       "priority = MAX(priority, ?), updated_at = ? WHERE id = ?");
        requeue.bind_all(submission.max_attempts, submission.priority, now, item.job_id);
        requeue.run();
        events.push_back({item.job_id, state == "cancelled" ? "cancelled" : "failed", "queued", "submitted again by "});
      } else {
        Statement raise = db.prepare("UPDATE jobs SET priority = MAX(priority, ?), stop_requested = 0 WHERE id = ?");
        raise.bind_all(submission.priority, item.job_id);
        raise.run();
        if (stop_requested) events.push_back({item.job_id, nullptr, nullptr, "cancellation withdrawn: needed by "});
      }
    }
    for (const PendingEvent& event : events) {
      add_event(db, event.job_id, event.from, event.to, event.why + by_sweep, std::nullopt);
    }
    for (std::size_t i = 0; i < submission.scenes.size(); ++i) {
      const Prepared& item = distinct[distinct_of[i]];
      Statement link = db.prepare("INSERT OR IGNORE INTO sweep_jobs (sweep_id, job_id, position) VALUES (?, ?, ?)");
      link.bind_all(out.sweep_id, item.job_id, static_cast<std::int64_t>(i));
      link.run();
      out.job_ids.push_back(item.job_id);
    }
    out.jobs = static_cast<std::int64_t>(distinct.size());
    return out;
  };

  // The jobs pass 2 created that no sweep took (a submission that failed after them): deleted,
  // or, where even that fails (the disk still full), left 'cancelled' (never claimed) for the
  // next submission to delete.
  const auto forget_unlinked = [&](Database& db, const std::vector<std::int64_t>& ids) {
    Transaction transaction(db, Transaction::Mode::immediate);
    for (const std::int64_t id : ids) {
      Statement remove = db.prepare(
          "DELETE FROM jobs WHERE id = ? AND state = 'cancelled' AND NOT EXISTS (SELECT 1 FROM sweep_jobs WHERE "
          "job_id = jobs.id) AND NOT EXISTS (SELECT 1 FROM job_events WHERE job_id = jobs.id)");
      remove.bind(1, id);
      remove.run();
    }
    transaction.commit();
  };
  {
    std::lock_guard lock(m_impl->mutex);
    if (!m_impl->unlinked_jobs.empty()) {
      try {
        forget_unlinked(m_impl->db, m_impl->unlinked_jobs);
        m_impl->unlinked_jobs.clear();
      } catch (const StoreError&) {
        // Still no room: they stay unclaimable; tried again at the next submission.
      }
    }
  }

  if (distinct.size() <= k_submit_chunk) {  // one transaction: all or nothing
    std::lock_guard lock(m_impl->mutex);
    Database& db = m_impl->db;
    Transaction transaction(db, Transaction::Mode::immediate);
    write_jobs(db, 0, distinct.size());
    SubmitResult out = write_sweep(db);
    transaction.commit();
    return out;
  }
  try {
    chunks([&](std::size_t begin, std::size_t end) {
      std::lock_guard lock(m_impl->mutex);
      Database& db = m_impl->db;
      Transaction transaction(db, Transaction::Mode::immediate);
      try {
        write_jobs(db, begin, end);
        transaction.commit();
      } catch (...) {
        // Rolled back: these ids were never stored (and may be another submission's soon).
        for (std::size_t k = begin; k < end; ++k) created[k] = false;
        throw;
      }
    });
    std::lock_guard lock(m_impl->mutex);
    Database& db = m_impl->db;
    Transaction transaction(db, Transaction::Mode::immediate);
    SubmitResult out = write_sweep(db);
    transaction.commit();
    return out;
  } catch (...) {
    std::vector<std::int64_t> ids;
    for (std::size_t k = 0; k < distinct.size(); ++k) {
      if (created[k] && distinct[k].job_id != 0) ids.push_back(distinct[k].job_id);
    }
    std::lock_guard lock(m_impl->mutex);
    try {
      forget_unlinked(m_impl->db, ids);
    } catch (const StoreError&) {
      m_impl->unlinked_jobs.insert(m_impl->unlinked_jobs.end(), ids.begin(), ids.end());
    }
    throw;
  }
}

std::vector<SweepInfo> JobStore::list_sweeps() {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(k_sweep_query + "GROUP BY s.id ORDER BY s.id DESC");
  std::vector<SweepInfo> out;
  while (select.step()) out.push_back(read_sweep(select));
  return out;
}

std::vector<SweepInfo> JobStore::list_child_sweeps(std::int64_t parent_id) {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(k_sweep_query + "WHERE s.parent_id = ? GROUP BY s.id ORDER BY s.id DESC");
  select.bind(1, parent_id);
  std::vector<SweepInfo> out;
  while (select.step()) out.push_back(read_sweep(select));
  return out;
}

JobStore::ChangeStamp JobStore::change_stamp() {
  std::lock_guard lock(m_impl->mutex);
  Statement version = m_impl->db.prepare("PRAGMA data_version");
  version.step();
  return {version.int64(0), m_impl->db.total_changes()};
}

std::int64_t JobStore::read_count() const { return m_impl->reads.load(); }

std::optional<SweepInfo> JobStore::get_sweep(std::int64_t sweep_id) {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(k_sweep_query + "WHERE s.id = ? GROUP BY s.id");
  select.bind(1, sweep_id);
  if (!select.step()) return std::nullopt;
  return read_sweep(select);
}

std::vector<JobInfo> JobStore::sweep_jobs(std::int64_t sweep_id) {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(std::string("SELECT ") + k_job_columns +
                                          " FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id "
                                          "LEFT JOIN results r ON r.job_id = j.id WHERE sj.sweep_id = ? ORDER BY j.id");
  select.bind(1, sweep_id);
  std::vector<JobInfo> out;
  while (select.step()) out.push_back(read_job(select));
  return out;
}

namespace {

// The members of sweep groups (a sweep and its child sweeps: those whose parent_id is it), as
// (root, sweep_id) rows: of the one sweep ?1 (`one` true) or of every sweep as a root. Children
// are found through the index on parent_id.
std::string group_members(bool one) {
  const std::string roots = one ? "SELECT id FROM sweeps WHERE id = ?1" : "SELECT id FROM sweeps";
  return "WITH root(id) AS (" + roots +
         "), member(root, sweep_id) AS ("
         " SELECT id, id FROM root"
         " UNION"
         " SELECT r.id, c.id FROM root r JOIN sweeps c ON c.parent_id = r.id)";
}

// The particle-steps computed by each group's done jobs, each job once per group, each family's
// preparation once per group (JobStore::computed_particle_steps), as (root, steps) rows. A
// family's preparation is the families row's (the worker that prepared it says), else what its
// jobs' results say they started from (result.preparation_particle_steps).
std::string computed_steps_query(bool one) {
  return group_members(one) +
         ", done AS (SELECT DISTINCT m.root, j.id, j.family_hash, COALESCE(j.particle_steps, 0) AS steps,"
         " COALESCE(f.preparation_particle_steps, CASE WHEN json_valid(r.result_json) THEN"
         " json_extract(r.result_json, '$.preparation_particle_steps') END, 0) AS prep"
         " FROM member m JOIN sweep_jobs sj ON sj.sweep_id = m.sweep_id JOIN jobs j ON j.id = sj.job_id"
         " LEFT JOIN families f ON f.family_hash = j.family_hash LEFT JOIN results r ON r.job_id = j.id"
         " WHERE j.state = 'done'),"
         " own AS (SELECT root, SUM(MAX(steps - prep, 0)) AS steps FROM done GROUP BY root),"
         " prep AS (SELECT root, SUM(prep) AS steps"
         " FROM (SELECT root, family_hash, MAX(prep) AS prep FROM done GROUP BY root, family_hash) GROUP BY root)"
         " SELECT r.id, COALESCE(own.steps, 0) + COALESCE(prep.steps, 0) FROM root r"
         " LEFT JOIN own ON own.root = r.id LEFT JOIN prep ON prep.root = r.id";
}

}  // namespace

std::int64_t JobStore::computed_particle_steps(std::int64_t sweep_id) {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(computed_steps_query(true));
  select.bind(1, sweep_id);
  return select.step() ? select.int64(1) : 0;
}

std::map<std::int64_t, std::int64_t> JobStore::computed_particle_steps_of_every_sweep() {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(computed_steps_query(false));
  std::map<std::int64_t, std::int64_t> out;
  while (select.step()) out.emplace(select.int64(0), select.int64(1));
  return out;
}

std::vector<SweepJobRow> JobStore::list_sweep_jobs(std::int64_t sweep_id, const std::vector<JobState>& states) {
  // Numbers are taken only when the result holds numbers there.
  std::string sql =
      group_members(true) +
      ", listed AS (SELECT j.*, CASE WHEN json_valid(r.result_json) THEN r.result_json END AS result, r.status AS "
      "status"
      " FROM jobs j LEFT JOIN results r ON r.job_id = j.id"
      " WHERE j.id IN (SELECT sj.job_id FROM sweep_jobs sj WHERE sj.sweep_id IN (SELECT sweep_id FROM member)))"
      " SELECT id, state, json_extract(scene_json, '$.phi0'), json_extract(scene_json, '$.H'),"
      " json_extract(scene_json, '$.f'),"
      " CASE WHEN json_type(scene_json, '$.seed') = 'integer' THEN json_extract(scene_json, '$.seed') END,"
      " attempts, max_attempts, COALESCE(status, ''),"
      " CASE WHEN json_type(result, '$.Q') IN ('integer', 'real') THEN json_extract(result, '$.Q') END,"
      " CASE WHEN json_type(result, '$.Q_err') IN ('integer', 'real') THEN json_extract(result, '$.Q_err') END,"
      " last_error,"
      " CASE WHEN json_type(result, '$.unstable.quantity') = 'text' THEN json_extract(result, '$.unstable.quantity')"
      " ELSE '' END"
      " FROM listed";
  if (!states.empty()) {
    sql += " WHERE state IN (";
    for (std::size_t i = 0; i < states.size(); ++i) sql += i == 0 ? "?" : ", ?";
    sql += ")";
  }
  sql += " ORDER BY id";

  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare(sql);
  select.bind(1, sweep_id);
  for (std::size_t i = 0; i < states.size(); ++i) select.bind(static_cast<int>(i) + 2, job_state_name(states[i]));
  std::vector<SweepJobRow> out;
  while (select.step()) {
    SweepJobRow row;
    row.id = select.int64(0);
    row.state = parse_job_state(select.text(1)).value_or(JobState::failed);
    row.phi0 = select.optional_real(2).value_or(0.0);
    row.H = select.optional_real(3).value_or(0.0);
    row.f = select.optional_real(4).value_or(0.0);
    row.seed = select.optional_int64(5);
    row.attempts = static_cast<int>(select.int64(6));
    row.max_attempts = static_cast<int>(select.int64(7));
    row.status = select.text(8);
    row.Q = select.optional_real(9);
    row.Q_err = select.optional_real(10);
    row.last_error = select.text(11);
    row.unstable_quantity = select.text(12);
    out.push_back(std::move(row));
  }
  return out;
}

std::optional<JobDetail> JobStore::get_job(std::int64_t job_id) {
  Impl::Reading reading(*m_impl);
  Database& db = reading.db();
  Transaction transaction(db, Transaction::Mode::deferred);  // one consistent snapshot
  Statement select = db.prepare(std::string("SELECT ") + k_job_columns +
                                " FROM jobs j LEFT JOIN results r ON r.job_id = j.id WHERE j.id = ?");
  select.bind(1, job_id);
  if (!select.step()) return std::nullopt;
  JobDetail detail;
  detail.job = read_job(select);
  Statement events =
      db.prepare("SELECT id, at, from_state, to_state, reason, worker_id FROM job_events WHERE job_id = ? ORDER BY id");
  events.bind(1, job_id);
  while (events.step()) {
    detail.events.push_back({events.int64(0), events.real(1), events.text(2), events.text(3), events.text(4),
                             events.is_null(5) ? std::string() : std::to_string(events.int64(5))});
  }
  Statement sweeps = db.prepare("SELECT sweep_id FROM sweep_jobs WHERE job_id = ? ORDER BY sweep_id");
  sweeps.bind(1, job_id);
  while (sweeps.step()) detail.sweep_ids.push_back(sweeps.int64(0));
  transaction.commit();
  return detail;
}

std::optional<CancelResult> JobStore::cancel_sweep(std::int64_t sweep_id) {
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  {
    Statement exists = db.prepare("SELECT 1 FROM sweeps WHERE id = ?");
    exists.bind(1, sweep_id);
    if (!exists.step()) return std::nullopt;
  }
  Statement mark = db.prepare("UPDATE sweeps SET cancelled_at = ? WHERE id = ? AND cancelled_at IS NULL");
  mark.bind_all(now_seconds(), sweep_id);
  mark.run();

  struct Member {
    std::int64_t id;
    std::string state;
    bool needed_elsewhere;
    bool stop_requested;
  };
  std::vector<Member> members;
  {
    Statement select =
        db.prepare("SELECT j.id, j.state, EXISTS (SELECT 1 FROM sweep_jobs o JOIN sweeps s ON s.id = o.sweep_id "
                   "WHERE o.job_id = j.id AND o.sweep_id <> ?1 AND s.cancelled_at IS NULL), j.stop_requested "
                   "FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id WHERE sj.sweep_id = ?1");
    select.bind(1, sweep_id);
    while (select.step())
      members.push_back({select.int64(0), select.text(1), select.int64(2) != 0, select.int64(3) != 0});
  }
  CancelResult out;
  const std::string reason = "sweep " + std::to_string(sweep_id) + " cancelled";
  for (const Member& job : members) {
    if (job.state != "queued" && job.state != "running") {
      continue;  // finished (done, failed, cancelled): nothing to cancel, nothing kept running
    } else if (job.needed_elsewhere) {
      ++out.kept;
    } else if (job.state == "queued") {
      Statement update = db.prepare("UPDATE jobs SET state = 'cancelled', updated_at = ? WHERE id = ?");
      update.bind_all(now_seconds(), job.id);
      update.run();
      add_event(db, job.id, "queued", "cancelled", reason, std::nullopt);
      ++out.cancelled;
    } else if (!job.stop_requested) {
      Statement update = db.prepare("UPDATE jobs SET stop_requested = 1, updated_at = ? WHERE id = ?");
      update.bind_all(now_seconds(), job.id);
      update.run();
      add_event(db, job.id, nullptr, nullptr, reason + ": the worker stops at its next heartbeat", std::nullopt);
      ++out.stopping;
    }
  }
  transaction.commit();
  return out;
}

Metrics JobStore::metrics(double alive_within_s) {
  Impl::Reading reading(*m_impl);
  Database& db = reading.db();
  Transaction transaction(db, Transaction::Mode::deferred);
  Metrics out;
  Statement states = db.prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state");
  while (states.step()) {
    const std::int64_t count = states.int64(1);
    switch (parse_job_state(states.text(0)).value_or(JobState::failed)) {
      case JobState::queued: out.jobs.queued += count; break;
      case JobState::running: out.jobs.running += count; break;
      case JobState::done: out.jobs.done += count; break;
      case JobState::failed: out.jobs.failed += count; break;
      case JobState::cancelled: out.jobs.cancelled += count; break;
    }
  }
  Statement sweeps = db.prepare("SELECT COUNT(*) FROM sweeps");
  sweeps.step();
  out.sweeps = sweeps.int64(0);
  Statement workers = db.prepare("SELECT COUNT(*) FROM workers WHERE stopped_at IS NULL AND last_seen >= ?");
  workers.bind(1, now_seconds() - alive_within_s);
  workers.step();
  out.workers_alive = workers.int64(0);
  Statement families = db.prepare("SELECT COUNT(*) FROM families WHERE prepared_path IS NOT NULL");
  families.step();
  out.families_prepared = families.int64(0);
  Statement rate = db.prepare(
      "SELECT COALESCE(SUM(CASE WHEN json_valid(progress_json) AND "
      "json_type(progress_json, '$.particle_steps_per_s') IN ('integer', 'real') "
      "THEN json_extract(progress_json, '$.particle_steps_per_s') END), 0) FROM jobs WHERE state = 'running'");
  rate.step();
  out.particle_steps_per_s = rate.real(0);
  transaction.commit();
  return out;
}

std::vector<WorkerInfo> JobStore::list_workers() {
  Impl::Reading reading(*m_impl);
  Statement select =
      reading.db().prepare("SELECT id, host, pid, started_at, last_seen, stopped_at FROM workers ORDER BY id");
  std::vector<WorkerInfo> out;
  while (select.step()) {
    out.push_back(
        {select.int64(0), select.text(1), select.int64(2), select.real(3), select.real(4), select.optional_real(5)});
  }
  return out;
}

std::optional<FamilyInfo> JobStore::get_family(const std::string& family_hash_text) {
  Impl::Reading reading(*m_impl);
  Statement select =
      reading.db().prepare(std::string("SELECT ") + k_family_columns + " FROM families WHERE family_hash = ?");
  select.bind(1, family_hash_text);
  if (!select.step()) return std::nullopt;
  return read_family(select);
}

std::vector<FamilyInfo> JobStore::list_families() {
  Impl::Reading reading(*m_impl);
  Statement select =
      reading.db().prepare(std::string("SELECT ") + k_family_columns + " FROM families ORDER BY phi0, H, family_hash");
  std::vector<FamilyInfo> out;
  while (select.step()) out.push_back(read_family(select));
  return out;
}

std::int64_t JobStore::register_worker(const std::string& host, std::int64_t pid) {
  std::lock_guard lock(m_impl->mutex);
  const double now = now_seconds();
  Statement insert = m_impl->db.prepare("INSERT INTO workers (host, pid, started_at, last_seen) VALUES (?, ?, ?, ?)");
  insert.bind_all(host, pid, now, now);
  insert.run();
  return m_impl->db.last_insert_rowid();
}

bool JobStore::has_worker(std::int64_t worker_id) {
  Impl::Reading reading(*m_impl);
  Statement select = reading.db().prepare("SELECT 1 FROM workers WHERE id = ?");
  select.bind(1, worker_id);
  return select.step();
}

void JobStore::worker_heartbeat(std::int64_t worker_id) {
  std::lock_guard lock(m_impl->mutex);
  Statement update = m_impl->db.prepare("UPDATE workers SET last_seen = ? WHERE id = ?");
  update.bind_all(now_seconds(), worker_id);
  update.run();
}

void JobStore::worker_stopped(std::int64_t worker_id) {
  std::lock_guard lock(m_impl->mutex);
  const double now = now_seconds();
  Statement update = m_impl->db.prepare("UPDATE workers SET last_seen = ?, stopped_at = ? WHERE id = ?");
  update.bind_all(now, now, worker_id);
  update.run();
}

std::optional<Lease> JobStore::claim(std::int64_t worker_id, double lease_seconds) {
  if (!(lease_seconds > 0.0)) {
    throw std::invalid_argument("lease_seconds must be positive, got " + std::to_string(lease_seconds));
  }
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  requeue_expired_locked(db);
  const double now = now_seconds();
  Lease lease;
  lease.token = new_token();
  lease.expires_at = now + lease_seconds;
  {
    Statement take = db.prepare(
        "UPDATE jobs SET state = 'running', owner = ?1, lease_token = ?2, lease_expires_at = ?3, "
        "attempts = attempts + 1, updated_at = ?4 "
        "WHERE id = (SELECT id FROM jobs WHERE state = 'queued' AND (physics_version IS NULL OR physics_version = ?5) "
        "ORDER BY priority DESC, id LIMIT 1) "
        "RETURNING id, hash, family_hash, scene_json, attempts, progress_json, max_attempts");
    take.bind_all(worker_id, lease.token, lease.expires_at, now, k_physics_version);
    if (!take.step()) {
      transaction.commit();  // keeps what requeue_expired_locked did
      return std::nullopt;
    }
    lease.job_id = take.int64(0);
    lease.hash = take.text(1);
    lease.family_hash = take.text(2);
    lease.scene_json = take.text(3);
    lease.attempt = static_cast<int>(take.int64(4));
    lease.progress_json = take.text(5);
    lease.max_attempts = static_cast<int>(take.int64(6));
    take.run();
  }
  add_event(db, lease.job_id, "queued", "running",
            "claimed by worker " + std::to_string(worker_id) + " (attempt " + std::to_string(lease.attempt) + ")",
            worker_id);
  Statement seen = db.prepare("UPDATE workers SET last_seen = ? WHERE id = ?");
  seen.bind_all(now, worker_id);
  seen.run();
  transaction.commit();
  return lease;
}

std::optional<Lease> JobStore::held_lease(std::int64_t job_id, const std::string& token) {
  Impl::Reading reading(*m_impl);
  Statement select =
      reading.db().prepare("SELECT hash, family_hash, scene_json, attempts, progress_json, lease_expires_at FROM jobs "
                           "WHERE id = ? AND state = 'running' AND lease_token = ?");
  select.bind_all(job_id, token);
  if (!select.step()) return std::nullopt;
  Lease lease;
  lease.job_id = job_id;
  lease.token = token;
  lease.hash = select.text(0);
  lease.family_hash = select.text(1);
  lease.scene_json = select.text(2);
  lease.attempt = static_cast<int>(select.int64(3));
  lease.progress_json = select.text(4);
  lease.expires_at = select.optional_real(5).value_or(0.0);
  return lease;
}

HeartbeatVerdict JobStore::heartbeat(std::int64_t job_id, const std::string& token, const std::string& progress_json,
                                     double lease_seconds) {
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  const std::optional<HeldJob> held = held_job(db, job_id, token);
  if (!held) return HeartbeatVerdict::lease_lost;
  const double now = now_seconds();
  Statement progress =
      db.prepare("UPDATE jobs SET progress_json = ?, lease_expires_at = ?, updated_at = ? WHERE id = ?");
  progress.bind_all(progress_json, now + lease_seconds, now, job_id);
  progress.run();
  Statement seen = db.prepare("UPDATE workers SET last_seen = ? WHERE id = ?");
  seen.bind_all(now, held->owner);
  seen.run();
  HeartbeatVerdict verdict = HeartbeatVerdict::proceed;
  if (held->stop_requested) {
    leave_running(db, job_id, "cancelled", held->attempts, nullptr);
    add_event(db, job_id, "running", "cancelled", "stopped at a heartbeat: its sweeps were cancelled", held->owner);
    verdict = HeartbeatVerdict::cancelled;
  }
  transaction.commit();
  return verdict;
}

WriteOutcome JobStore::complete(std::int64_t job_id, const std::string& token, const std::string& result_json) {
  json result;
  try {
    result = json::parse(result_json);
  } catch (const json::parse_error& error) {
    throw std::invalid_argument(std::string("result_json must be a JSON object: ") + error.what());
  }
  if (!result.is_object()) throw std::invalid_argument("result_json must be a JSON object");
  const std::string status = result.value("status", std::string());
  const bool unstable = status == "unstable";
  std::optional<std::int64_t> particle_steps;
  if (result.contains("particle_steps") && result["particle_steps"].is_number_integer()) {
    particle_steps = result["particle_steps"].get<std::int64_t>();
  }
  std::optional<std::int64_t> physics_version;  // of the build that computed it
  if (result.contains("provenance") && result["provenance"].is_object() &&
      result["provenance"].contains("physics_version") && result["provenance"]["physics_version"].is_number_integer()) {
    physics_version = result["provenance"]["physics_version"].get<std::int64_t>();
  }
  std::optional<double> relaxed_pressure;
  if (result.contains("relaxed") && result["relaxed"].is_object() && result["relaxed"].contains("plate_pressure") &&
      result["relaxed"]["plate_pressure"].is_number()) {
    relaxed_pressure = result["relaxed"]["plate_pressure"].get<double>();
  }

  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  const std::optional<HeldJob> held = held_job(db, job_id, token);
  if (!held) return WriteOutcome::lease_lost;
  const double now = now_seconds();
  Statement store =
      db.prepare("INSERT OR REPLACE INTO results (job_id, kind, status, result_json, created_at, physics_version) "
                 "VALUES (?, 'scene', ?, ?, ?, ?)");
  store.bind_all(job_id, status, result_json, now, physics_version);
  store.run();
  Statement steps = db.prepare("UPDATE jobs SET particle_steps = ? WHERE id = ?");
  steps.bind(1, particle_steps).bind(2, job_id);
  steps.run();
  if (unstable) {
    const std::string error = "unstable: " + result.value("reason", std::string("no reason given"));
    leave_running(db, job_id, "failed", held->attempts, &error);
    add_event(db, job_id, "running", "failed", error + " (deterministic, not retried)", held->owner);
  } else {
    const std::string empty;
    leave_running(db, job_id, "done", held->attempts, &empty);
    add_event(db, job_id, "running", "done", "completed: status " + status, held->owner);
  }
  if (relaxed_pressure && !unstable) {  // an unstable run may have blown up before relaxing
    Statement pressure = db.prepare(
        "UPDATE families SET relaxed_plate_pressure = ? WHERE family_hash = ? AND relaxed_plate_pressure IS NULL");
    pressure.bind_all(*relaxed_pressure, held->family_hash);
    pressure.run();
  }
  transaction.commit();
  return WriteOutcome::applied;
}

WriteOutcome JobStore::fail(std::int64_t job_id, const std::string& token, const std::string& error, bool retryable) {
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  const std::optional<HeldJob> held = held_job(db, job_id, token);
  if (!held) return WriteOutcome::lease_lost;
  if (held->stop_requested) {
    leave_running(db, job_id, "cancelled", held->attempts, &error);
    add_event(db, job_id, "running", "cancelled", "failed after cancellation: " + error, held->owner);
  } else if (!retryable || held->attempts >= held->max_attempts) {
    leave_running(db, job_id, "failed", held->attempts, &error);
    add_event(db, job_id, "running", "failed",
              error + (retryable ? " (attempt " + std::to_string(held->attempts) + " of " +
                                       std::to_string(held->max_attempts) + ", no attempts left)"
                                 : " (not retryable)"),
              held->owner);
  } else {
    leave_running(db, job_id, "queued", held->attempts, &error);
    add_event(db, job_id, "running", "queued",
              error + " (attempt " + std::to_string(held->attempts) + " of " + std::to_string(held->max_attempts) +
                  ", will retry)",
              held->owner);
  }
  transaction.commit();
  return WriteOutcome::applied;
}

WriteOutcome JobStore::release(std::int64_t job_id, const std::string& token, const std::string& reason) {
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  const std::optional<HeldJob> held = held_job(db, job_id, token);
  if (!held) return WriteOutcome::lease_lost;
  const int attempts = std::max(0, held->attempts - 1);
  if (held->stop_requested) {
    leave_running(db, job_id, "cancelled", attempts, nullptr);
    add_event(db, job_id, "running", "cancelled", "released after cancellation: " + reason, held->owner);
  } else {
    leave_running(db, job_id, "queued", attempts, nullptr);
    add_event(db, job_id, "running", "queued", "released, attempt not counted: " + reason, held->owner);
  }
  transaction.commit();
  return WriteOutcome::applied;
}

WriteOutcome JobStore::note(std::int64_t job_id, const std::string& token, const std::string& reason) {
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  const std::optional<HeldJob> held = held_job(db, job_id, token);
  if (!held) return WriteOutcome::lease_lost;
  add_event(db, job_id, nullptr, nullptr, reason, held->owner);
  transaction.commit();
  return WriteOutcome::applied;
}

PreparationClaim JobStore::claim_preparation(const std::string& family_hash_text, const std::string& scene_json,
                                             std::int64_t worker_id, double lock_seconds) {
  std::optional<Scene> scene;
  if (!scene_json.empty()) scene = parse_scene_text(scene_json);
  std::lock_guard lock(m_impl->mutex);
  Database& db = m_impl->db;
  Transaction transaction(db, Transaction::Mode::immediate);
  if (scene) {
    if (family_hash(*scene) != family_hash_text) {
      throw std::invalid_argument("scene_json belongs to family " + family_hash(*scene) + ", not " + family_hash_text);
    }
    ensure_family(db, *scene);
  }
  Statement select =
      db.prepare("SELECT prepared_path, preparing_worker, preparing_until FROM families WHERE family_hash = ?");
  select.bind(1, family_hash_text);
  if (!select.step()) {
    throw std::invalid_argument("unknown family " + family_hash_text + "; pass the scene_json of one of its scenes");
  }
  const double now = now_seconds();
  PreparationClaim verdict = PreparationClaim::yours;
  if (!select.is_null(0) && !select.text(0).empty()) {
    verdict = PreparationClaim::ready;
  } else if (!select.is_null(1) && select.int64(1) != worker_id && select.real(2) > now) {
    verdict = PreparationClaim::busy;
  }
  if (verdict != PreparationClaim::yours) {
    transaction.commit();  // keeps the family row ensure_family may have added
    return verdict;
  }
  Statement take = db.prepare("UPDATE families SET preparing_worker = ?, preparing_until = ? WHERE family_hash = ?");
  take.bind_all(worker_id, now + lock_seconds, family_hash_text);
  take.run();
  transaction.commit();
  return PreparationClaim::yours;
}

bool JobStore::finish_preparation(const std::string& family_hash_text, std::int64_t worker_id,
                                  const std::string& prepared_path, std::int64_t preparation_particle_steps) {
  // Fenced on the lock: a worker told busy, or one whose lock expired, publishes nothing, and a
  // published state is never replaced (forget_prepared first).
  std::lock_guard lock(m_impl->mutex);
  Statement update = m_impl->db.prepare(
      "UPDATE families SET prepared_path = ?, preparation_particle_steps = ?, preparing_worker = NULL, "
      "preparing_until = NULL WHERE family_hash = ? AND preparing_worker = ? AND preparing_until > ? "
      "AND (prepared_path IS NULL OR prepared_path = '')");
  update.bind_all(prepared_path, preparation_particle_steps, family_hash_text, worker_id, now_seconds());
  update.run();
  return m_impl->db.changes() > 0;
}

void JobStore::abandon_preparation(const std::string& family_hash_text, std::int64_t worker_id) {
  std::lock_guard lock(m_impl->mutex);
  Statement update = m_impl->db.prepare("UPDATE families SET preparing_worker = NULL, preparing_until = NULL "
                                        "WHERE family_hash = ? AND preparing_worker = ?");
  update.bind_all(family_hash_text, worker_id);
  update.run();
}

void JobStore::forget_prepared(const std::string& family_hash_text) {
  std::lock_guard lock(m_impl->mutex);
  Statement update = m_impl->db.prepare("UPDATE families SET prepared_path = NULL WHERE family_hash = ?");
  update.bind(1, family_hash_text);
  update.run();
}

}  // namespace jamflow::store
