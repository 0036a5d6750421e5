// The store's identity of a job: the canonical text with its physics version, hashed with
// XXH3-128 and compared in full on every hash match; the schema-1 -> 2 migration.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <fstream>
#include <map>
#include <sstream>

#include "jamflow/physics_version.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/store/job_store.hpp"
#include "store_test_support.hpp"

namespace jamflow::store {
namespace {

using testing::TempDir;
using testing::tiny_scene;

// A raw SQLite connection, for what another build would have left in the file.
class RawDatabase {
 public:
  explicit RawDatabase(const std::string& path) {
    if (sqlite3_open(path.c_str(), &m_db) != SQLITE_OK) throw std::runtime_error("cannot open " + path);
  }
  ~RawDatabase() { sqlite3_close(m_db); }
  RawDatabase(const RawDatabase&) = delete;
  RawDatabase& operator=(const RawDatabase&) = delete;
  void exec(const std::string& sql) {
    char* error = nullptr;
    if (sqlite3_exec(m_db, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
      const std::string message = error ? error : "unknown error";
      sqlite3_free(error);
      throw std::runtime_error(message + " in: " + sql.substr(0, 200));
    }
  }
  // Every row of a query, each column as text ("NULL" for null).
  std::vector<std::vector<std::string>> rows(const std::string& sql) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(m_db, sql.c_str(), -1, &statement, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string(sqlite3_errmsg(m_db)) + " in: " + sql);
    }
    std::vector<std::vector<std::string>> out;
    while (sqlite3_step(statement) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int c = 0; c < sqlite3_column_count(statement); ++c) {
        const auto* text = sqlite3_column_text(statement, c);
        row.emplace_back(text ? reinterpret_cast<const char*>(text) : "NULL");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(statement);
    return out;
  }

 private:
  sqlite3* m_db = nullptr;
};

std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string result_of_this_build(double Q) {
  return nlohmann::json{{"status", "flowing"},
                        {"particle_steps", 1000},
                        {"Q", Q},
                        {"provenance", {{"physics_version", k_physics_version}}}}
      .dump();
}

// Submits one scene, runs it through claim and complete with a result of this build.
std::int64_t computed_job(JobStore& store, const std::string& scene) {
  const SubmitResult sweep = store.submit_sweep({"first", "{}", 0, 3, {scene}});
  const std::int64_t worker = store.register_worker("host", 1);
  const std::optional<Lease> lease = store.claim(worker, 30.0);
  EXPECT_TRUE(lease && lease->job_id == sweep.job_ids[0]);
  EXPECT_EQ(store.complete(lease->job_id, lease->token, result_of_this_build(0.25)), WriteOutcome::applied);
  return sweep.job_ids[0];
}

TEST(Identity, ResultsAreLabelledWithThePhysicsVersionThatMadeThem) {
  TempDir dir;
  JobStore store = JobStore::open(dir.file("queue.db"));
  const std::int64_t job = computed_job(store, tiny_scene(0.01));
  const JobInfo info = store.get_job(job)->job;
  EXPECT_EQ(info.physics_version, k_physics_version);
  EXPECT_EQ(info.result_physics_version, k_physics_version);
  EXPECT_NE(info.scene_json.find("\"physics_version\":" + std::to_string(k_physics_version)), std::string::npos)
      << info.scene_json;
  // The same physics again is reused.
  EXPECT_EQ(store.submit_sweep({"again", "{}", 0, 3, {tiny_scene(0.01)}}).reused, 1);
}

// After a bump of k_physics_version, a scene's canonical text names the new version, so the
// job the previous version computed is not reused: the scene is queued and computed again.
// The database is made as the previous build leaves it: the same scene, stored under version
// k - 1 (its canonical text, hash and family), with a done result of that version.
TEST(Identity, APhysicsVersionBumpRecomputesInsteadOfReusing) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  std::int64_t old_job = 0;
  {
    JobStore store = JobStore::open(path);
    old_job = computed_job(store, tiny_scene(0.01));
  }
  Scene previous = parse_scene_text(tiny_scene(0.01));
  previous.physics_version = k_physics_version - 1;
  {
    RawDatabase raw(path);
    raw.exec("UPDATE jobs SET scene_json = " + quoted(canonical_text(previous)) +
             ", hash = " + quoted(scene_hash(previous)) + ", family_hash = " + quoted(family_hash(previous)) +
             ", physics_version = " + std::to_string(previous.physics_version) +
             " WHERE id = " + std::to_string(old_job));
    raw.exec("UPDATE results SET physics_version = " + std::to_string(previous.physics_version));
  }
  JobStore store = JobStore::open(path);
  const SubmitResult again = store.submit_sweep({"after the bump", "{}", 0, 3, {tiny_scene(0.01)}});
  EXPECT_EQ(again.reused, 0);
  ASSERT_EQ(again.job_ids.size(), 1u);
  EXPECT_NE(again.job_ids[0], old_job);
  const JobInfo fresh = store.get_job(again.job_ids[0])->job;
  EXPECT_EQ(fresh.state, JobState::queued);
  EXPECT_EQ(fresh.physics_version, k_physics_version);
  EXPECT_FALSE(store.get_job(old_job)->job.result_json.empty());  // the old result stays readable
  EXPECT_EQ(store.get_job(old_job)->job.result_physics_version, k_physics_version - 1);
  // The new job is computed: a worker claims it.
  const std::int64_t worker = store.register_worker("host", 2);
  const std::optional<Lease> lease = store.claim(worker, 30.0);
  ASSERT_TRUE(lease);
  EXPECT_EQ(lease->job_id, again.job_ids[0]);
}

// A worker computes only its own physics version: a job queued by a build of another version
// waits for a worker of that version.
TEST(Identity, AWorkerClaimsOnlyItsOwnPhysicsVersion) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  std::int64_t job = 0;
  {
    JobStore store = JobStore::open(path);
    job = store.submit_sweep({"s", "{}", 0, 3, {tiny_scene(0.01)}}).job_ids[0];
  }
  {
    RawDatabase raw(path);
    raw.exec("UPDATE jobs SET physics_version = " + std::to_string(k_physics_version + 1));
  }
  JobStore store = JobStore::open(path);
  const std::int64_t worker = store.register_worker("host", 3);
  EXPECT_FALSE(store.claim(worker, 30.0));
  EXPECT_EQ(store.get_job(job)->job.state, JobState::queued);
}

// A hash match is not enough: a stored job whose canonical text differs (what a hash
// collision looks like) is never reused; the submission is refused and nothing is written.
TEST(Identity, AHashMatchWithAnotherCanonicalTextIsNotReused) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  std::int64_t job = 0;
  {
    JobStore store = JobStore::open(path);
    job = computed_job(store, tiny_scene(0.01));
  }
  {
    RawDatabase raw(path);  // another scene stored under this scene's hash
    raw.exec("UPDATE jobs SET scene_json = " + quoted(canonical_text(parse_scene_text(tiny_scene(0.02)))) +
             " WHERE id = " + std::to_string(job));
  }
  JobStore store = JobStore::open(path);
  const std::size_t sweeps = store.list_sweeps().size();
  try {
    store.submit_sweep({"collides", "{}", 0, 3, {tiny_scene(0.01)}});
    ADD_FAILURE() << "a job with another canonical text was reused";
  } catch (const StoreError& error) {
    EXPECT_NE(std::string(error.what()).find("hash collision"), std::string::npos) << error.what();
  }
  EXPECT_EQ(store.list_sweeps().size(), sweeps);
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// tests/store/fixtures/store_v1.sql is a database made by the server, CLI and worker of commit
// f05c1d8 (store schema 1; make_v1_db.sh says how): two sweeps, six done jobs with results, a
// cancelled one. Opening it migrates it to schema 2 with every row intact; its results are
// labelled pre-versioning (no physics version) and are not reused by a new submission.
TEST(Identity, ASchemaOneDatabaseMigratesWithEveryResultIntact) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  const std::string jobs_sql =
      "SELECT id, hash, family_hash, scene_json, state, attempts, created_at FROM jobs ORDER BY id";
  const std::string results_sql = "SELECT job_id, kind, status, result_json, created_at FROM results ORDER BY job_id";
  const std::string sweeps_sql =
      "SELECT id, name, request_json, priority, created_at, cancelled_at FROM sweeps ORDER BY id";
  std::vector<std::vector<std::string>> jobs_before, results_before, sweeps_before, events_before, families_before;
  {
    RawDatabase raw(path);
    raw.exec(read_text(std::string(JAMFLOW_STORE_FIXTURES) + "/store_v1.sql"));
    ASSERT_EQ(raw.rows("PRAGMA user_version").at(0).at(0), "1");
    jobs_before = raw.rows(jobs_sql);
    results_before = raw.rows(results_sql);
    sweeps_before = raw.rows(sweeps_sql);
    events_before = raw.rows("SELECT * FROM job_events ORDER BY id");
    families_before = raw.rows("SELECT * FROM families ORDER BY family_hash");
  }
  ASSERT_EQ(results_before.size(), 6u);
  ASSERT_EQ(jobs_before.size(), 7u);

  JobStore store = JobStore::open(path);
  EXPECT_EQ(store.integrity_check(), "ok");
  {
    RawDatabase raw(path);
    EXPECT_EQ(raw.rows("PRAGMA user_version").at(0).at(0), std::to_string(JobStore::schema_version()));
    EXPECT_EQ(raw.rows(jobs_sql), jobs_before);
    EXPECT_EQ(raw.rows(results_sql), results_before);
    EXPECT_EQ(raw.rows(sweeps_sql), sweeps_before);
    EXPECT_EQ(raw.rows("SELECT COUNT(*) FROM sweeps WHERE parent_id IS NOT NULL").at(0).at(0), "0");
    EXPECT_EQ(raw.rows("SELECT * FROM job_events ORDER BY id"), events_before);
    EXPECT_EQ(raw.rows("SELECT * FROM families ORDER BY family_hash"), families_before);
  }
  EXPECT_EQ(JobStore::schema_version(), 4);
  // Through the store's API: every result readable, labelled pre-versioning.
  for (const auto& row : results_before) {
    const std::optional<JobDetail> detail = store.get_job(std::stoll(row[0]));
    ASSERT_TRUE(detail);
    EXPECT_EQ(detail->job.state, JobState::done);
    EXPECT_EQ(detail->job.result_json, row[3]);
    EXPECT_FALSE(detail->job.physics_version);
    EXPECT_FALSE(detail->job.result_physics_version);
  }
  const std::optional<SweepInfo> sweep = store.get_sweep(1);
  ASSERT_TRUE(sweep);
  EXPECT_EQ(sweep->counts.done, 6);
  EXPECT_EQ(store.list_sweep_jobs(1).size(), 6u);
  // The same scene again is computed again, under this build's physics version.
  const std::string old_scene = jobs_before.at(0).at(3);
  const SubmitResult again = store.submit_sweep({"again", "{}", 0, 3, {old_scene}});
  EXPECT_EQ(again.reused, 0);
  EXPECT_EQ(store.get_job(again.job_ids[0])->job.physics_version, k_physics_version);
}

// Migration 4: an fc_search's rounds named their parent in their request ("fc_search_parent")
// up to schema 3; the column parent_id is filled from it, for a parent that is an fc_search only,
// and the groups stay what they were.
TEST(Identity, ASchemaOneDatabaseKeepsItsSearchRoundsAsChildren) {
  TempDir dir;
  const std::string path = dir.file("queue.db");
  {
    RawDatabase raw(path);
    raw.exec(read_text(std::string(JAMFLOW_STORE_FIXTURES) + "/store_v1.sql"));
    raw.exec("INSERT INTO sweeps (id, name, request_json, priority, created_at) VALUES "
             "(10, 'search', '{\"fc_search\": {}}', 0, 1.0), "
             "(11, 'search/fc_search', '{\"fc_search_parent\": 10, \"forces\": []}', 0, 2.0), "
             "(12, 'stray', '{\"fc_search_parent\": 1}', 0, 3.0), "
             "(13, 'not json', 'not json', 0, 4.0)");
  }
  JobStore store = JobStore::open(path);
  EXPECT_EQ(store.integrity_check(), "ok");
  const auto children = store.list_child_sweeps(10);
  ASSERT_EQ(children.size(), 1u);
  EXPECT_EQ(children[0].id, 11);
  EXPECT_EQ(store.get_sweep(11)->parent_id, std::optional<std::int64_t>(10));
  EXPECT_FALSE(store.get_sweep(12)->parent_id);  // sweep 1 is a grid: no parent of rounds
  EXPECT_FALSE(store.get_sweep(13)->parent_id);
  EXPECT_TRUE(store.list_child_sweeps(1).empty());
}

}  // namespace
}  // namespace jamflow::store
