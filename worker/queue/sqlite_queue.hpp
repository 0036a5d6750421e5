// The JobQueue over the local SQLite job store (server/store): the worker and the database on
// one machine's local disk. Checkpoints and prepared states are files in the data folder:
// DIR/<job hash>.ckpt and DIR/prepared-<family hash>.ckpt, written atomically.
//
// The database file is pinned: a worker never creates one unless asked (--create; otherwise only
// jamflow-server does, so a mistyped --db is an error, not a new empty queue), and every queue
// opened from a SqliteQueueSource, in the process that made it or in a child forked from it,
// checks that the path still names the same file (device and inode) when it opens and before
// each claim.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "jamflow/common/file_identity.hpp"
#include "job_queue.hpp"

namespace jamflow::worker {

enum class DatabaseCreation { never, when_missing };

class SqliteQueueSource {
 public:
  // Opens (with when_missing: creates) and migrates the store at db_path once, and records which
  // file it is. Throws std::runtime_error naming --create when the file is missing and creation
  // is never, StoreError when it cannot be opened. data_dir is created when missing.
  SqliteQueueSource(std::string db_path, std::string data_dir, DatabaseCreation creation);
  // A queue over the recorded file. Throws QueueGone when the path no longer names it.
  std::unique_ptr<JobQueue> open() const;

 private:
  std::string m_db_path;
  std::string m_data_dir;
  std::optional<common::FileIdentity> m_identity;
};

}  // namespace jamflow::worker
