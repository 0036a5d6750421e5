// RAII over the SQLite C API: the connection, prepared statements and transactions.
//
// Every sqlite3* and sqlite3_stmt* is owned by a std::unique_ptr with a deleter; a Transaction
// rolls back in its destructor unless committed. Errors throw StoreError (busy() set for
// SQLITE_BUSY / SQLITE_LOCKED, which outlived the busy timeout).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <sqlite3.h>

#include "jamflow/store/job_store.hpp"

namespace jamflow::store::detail {

struct ConnectionCloser {
  void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
};
struct StatementFinalizer {
  void operator()(sqlite3_stmt* statement) const noexcept { sqlite3_finalize(statement); }
};

class Statement;

class Database {
 public:
  // Opens read-write, creating the file; sets the busy timeout. Throws StoreError.
  static Database open(const std::string& path, int busy_timeout_ms);
  // Opens an existing file read-only (SQLITE_OPEN_READONLY); sets the busy timeout. Throws StoreError.
  static Database open_read_only(const std::string& path, int busy_timeout_ms);

  // Runs SQL text without parameters (pragmas, schema, BEGIN/COMMIT).
  void exec(const std::string& sql);
  Statement prepare(std::string_view sql);
  std::int64_t last_insert_rowid() const;
  // Rows this connection inserted, updated or deleted since it opened (sqlite3_total_changes64).
  std::int64_t total_changes() const;
  int changes() const;
  sqlite3* get() const { return m_db.get(); }
  // True when the file this connection opened is no longer the one at its path (renamed,
  // deleted or replaced since: SQLITE_FCNTL_HAS_MOVED, which compares the path's inode now).
  bool file_has_moved() const;
  // No transaction open and no statement alive: nothing holds a snapshot of the database.
  bool holds_no_snapshot() const;
  [[noreturn]] void fail(int code, const std::string& context) const;

 private:
  explicit Database(std::unique_ptr<sqlite3, ConnectionCloser> db) : m_db(std::move(db)) {}
  std::unique_ptr<sqlite3, ConnectionCloser> m_db;
};

// A prepared statement with 1-based bound parameters and 0-based columns.
class Statement {
 public:
  Statement(const Database& db, sqlite3_stmt* statement) : m_db(&db), m_statement(statement) {}

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view value);
  Statement& bind(int index, const std::string& value) { return bind(index, std::string_view(value)); }
  Statement& bind(int index, const char* value) { return bind(index, std::string_view(value)); }
  Statement& bind_null(int index);
  template <class T> Statement& bind(int index, const std::optional<T>& value) {
    return value ? bind(index, *value) : bind_null(index);
  }
  // Binds the arguments to parameters 1, 2, ...
  template <class... Args> Statement& bind_all(const Args&... args) {
    int index = 0;
    (bind(++index, args), ...);
    return *this;
  }

  // Advances; true when a row is available.
  bool step();
  // Steps to completion (statements that return no rows, or whose rows are not needed).
  void run();

  bool is_null(int column) const;
  std::int64_t int64(int column) const;
  double real(int column) const;
  std::string text(int column) const;
  std::optional<double> optional_real(int column) const;
  std::optional<std::int64_t> optional_int64(int column) const;

 private:
  const Database* m_db;
  std::unique_ptr<sqlite3_stmt, StatementFinalizer> m_statement;
};

// BEGIN (DEFERRED for reads, IMMEDIATE for read-then-write: the write lock is taken up front
// so two writers never deadlock on an upgrade). Rolls back unless commit() ran.
class Transaction {
 public:
  enum class Mode { deferred, immediate };
  Transaction(Database& db, Mode mode);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& m_db;
  bool m_open = true;
};

}  // namespace jamflow::store::detail
