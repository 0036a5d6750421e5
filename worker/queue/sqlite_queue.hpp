// The JobQueue over the local SQLite job store (server/store): the worker and the database on
// one machine's local disk. Checkpoints and prepared states are files in the data folder:
// DIR/<job hash>.ckpt and DIR/prepared-<family hash>.ckpt, written atomically.
#pragma once

#include <memory>
#include <string>

#include "job_queue.hpp"

namespace jamflow::worker {

// Opens the store at db_path (migrating it when needed; StoreError when it cannot); checkpoints
// and prepared states live in data_dir (created when missing).
std::unique_ptr<JobQueue> open_sqlite_queue(const std::string& db_path, const std::string& data_dir);

}  // namespace jamflow::worker
