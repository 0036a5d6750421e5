// Read-only SQLite connections for the job store's read methods. Under WAL a reader sees the
// last committed state and neither waits for the writer nor blocks it, so the server's request
// threads and the f_c search driver read in parallel, while every write stays serialised on the
// store's one writer connection (JobStore's mutex and BEGIN IMMEDIATE).
//
// A connection is borrowed for one read method and handed back by the borrow's destructor;
// connections are opened on demand (as many as there are concurrent readers) and at most
// `max_idle` are kept open between reads. A connection goes back idle only with no transaction
// open and no statement alive, so no read sees a snapshot older than its own start.
//
// Every connection reads the file the writer has open: the pool is given that file's device
// and inode (pinned when the writer opened it) and opens no connection once the path names
// another file (deleted, or replaced by a rename): a reader opened then would read a different
// database, with the old file's -wal and -shm beside it. borrow() then answers nullopt and the
// caller reads through the writer's connection.
#pragma once

#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "jamflow/common/file_identity.hpp"
#include "sqlite_handle.hpp"

namespace jamflow::store::detail {

class ReaderPool {
 public:
  // `writers_file`: the identity of the file the writer connection has open, at `path`.
  ReaderPool(std::string path, common::FileIdentity writers_file, int busy_timeout_ms, std::size_t max_idle);
  ReaderPool(const ReaderPool&) = delete;
  ReaderPool& operator=(const ReaderPool&) = delete;

  // One connection, this thread's until the Borrowed is destroyed.
  class Borrowed {
   public:
    Borrowed(ReaderPool& pool, Database db) : m_pool(&pool), m_db(std::move(db)) {}
    ~Borrowed();
    Borrowed(Borrowed&& other) noexcept : m_pool(other.m_pool), m_db(std::move(other.m_db)) { other.m_db.reset(); }
    Borrowed(const Borrowed&) = delete;
    Borrowed& operator=(const Borrowed&) = delete;
    Borrowed& operator=(Borrowed&&) = delete;
    Database& db() { return *m_db; }

   private:
    ReaderPool* m_pool;
    std::optional<Database> m_db;
  };

  // An idle connection, or a new read-only one on the writer's file; nullopt when the path no
  // longer names that file (no connection is opened then). Throws StoreError when SQLite cannot
  // open the file.
  std::optional<Borrowed> borrow();

 private:
  void give_back(Database db);
  // A new read-only connection, checked to have opened the writer's file; nullopt otherwise.
  std::optional<Database> open_on_writers_file() const;

  std::string m_path;
  common::FileIdentity m_writers_file;
  int m_busy_timeout_ms;
  std::size_t m_max_idle;
  std::mutex m_mutex;
  std::vector<Database> m_idle;
};

}  // namespace jamflow::store::detail
