// The SQLite RAII layer: error mapping, binding, stepping, transactions.
#include "sqlite_handle.hpp"

namespace jamflow::store::detail {

namespace {

std::unique_ptr<sqlite3, ConnectionCloser> open_connection(const std::string& path, int flags, int busy_timeout_ms) {
  sqlite3* raw = nullptr;
  const int code = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  std::unique_ptr<sqlite3, ConnectionCloser> db(raw);
  if (code != SQLITE_OK) {
    const std::string detail = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(code);
    throw StoreError("cannot open the job database '" + path + "': " + detail);
  }
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, busy_timeout_ms);
  return db;
}

}  // namespace

Database Database::open_read_only(const std::string& path, int busy_timeout_ms) {
  return Database(open_connection(path, SQLITE_OPEN_READONLY, busy_timeout_ms));
}

Database Database::open(const std::string& path, int busy_timeout_ms) {
  return Database(open_connection(path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, busy_timeout_ms));
}

void Database::fail(int code, const std::string& context) const {
  const int primary = code & 0xff;
  const bool busy = primary == SQLITE_BUSY || primary == SQLITE_LOCKED;
  throw StoreError(context + ": " + sqlite3_errmsg(m_db.get()) + (busy ? " (the database stayed busy; retry)" : ""),
                   busy);
}

void Database::exec(const std::string& sql) {
  char* message = nullptr;
  const int code = sqlite3_exec(m_db.get(), sql.c_str(), nullptr, nullptr, &message);
  if (code != SQLITE_OK) {
    std::unique_ptr<char, decltype(&sqlite3_free)> owned(message, &sqlite3_free);
    const int primary = code & 0xff;
    throw StoreError("sqlite: " + std::string(owned ? owned.get() : sqlite3_errstr(code)),
                     primary == SQLITE_BUSY || primary == SQLITE_LOCKED);
  }
}

Statement Database::prepare(std::string_view sql) {
  sqlite3_stmt* raw = nullptr;
  const int code = sqlite3_prepare_v2(m_db.get(), sql.data(), static_cast<int>(sql.size()), &raw, nullptr);
  if (code != SQLITE_OK) {
    sqlite3_finalize(raw);
    fail(code, "cannot prepare SQL '" + std::string(sql.substr(0, 60)) + "'");
  }
  return Statement(*this, raw);
}

bool Database::file_has_moved() const {
  int moved = 0;
  if (sqlite3_file_control(m_db.get(), "main", SQLITE_FCNTL_HAS_MOVED, &moved) != SQLITE_OK) return true;
  return moved != 0;
}

bool Database::holds_no_snapshot() const {
  return sqlite3_get_autocommit(m_db.get()) != 0 && sqlite3_next_stmt(m_db.get(), nullptr) == nullptr;
}

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(m_db.get()); }
std::int64_t Database::total_changes() const { return sqlite3_total_changes64(m_db.get()); }
int Database::changes() const { return sqlite3_changes(m_db.get()); }

Statement& Statement::bind(int index, std::int64_t value) {
  const int code = sqlite3_bind_int64(m_statement.get(), index, value);
  if (code != SQLITE_OK) m_db->fail(code, "cannot bind parameter " + std::to_string(index));
  return *this;
}

Statement& Statement::bind(int index, double value) {
  const int code = sqlite3_bind_double(m_statement.get(), index, value);
  if (code != SQLITE_OK) m_db->fail(code, "cannot bind parameter " + std::to_string(index));
  return *this;
}

Statement& Statement::bind(int index, std::string_view value) {
  const int code =
      sqlite3_bind_text64(m_statement.get(), index, value.data(), value.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (code != SQLITE_OK) m_db->fail(code, "cannot bind parameter " + std::to_string(index));
  return *this;
}

Statement& Statement::bind_null(int index) {
  const int code = sqlite3_bind_null(m_statement.get(), index);
  if (code != SQLITE_OK) m_db->fail(code, "cannot bind parameter " + std::to_string(index));
  return *this;
}

bool Statement::step() {
  const int code = sqlite3_step(m_statement.get());
  if (code == SQLITE_ROW) return true;
  if (code == SQLITE_DONE) return false;
  m_db->fail(code, "sqlite statement failed");
}

void Statement::run() {
  while (step()) {
  }
}

bool Statement::is_null(int column) const { return sqlite3_column_type(m_statement.get(), column) == SQLITE_NULL; }
std::int64_t Statement::int64(int column) const { return sqlite3_column_int64(m_statement.get(), column); }
double Statement::real(int column) const { return sqlite3_column_double(m_statement.get(), column); }

std::string Statement::text(int column) const {
  const auto* bytes = sqlite3_column_text(m_statement.get(), column);
  if (bytes == nullptr) return {};
  return std::string(reinterpret_cast<const char*>(bytes),
                     static_cast<std::size_t>(sqlite3_column_bytes(m_statement.get(), column)));
}

std::optional<double> Statement::optional_real(int column) const {
  if (is_null(column)) return std::nullopt;
  return real(column);
}

std::optional<std::int64_t> Statement::optional_int64(int column) const {
  if (is_null(column)) return std::nullopt;
  return int64(column);
}

Transaction::Transaction(Database& db, Mode mode) : m_db(db) {
  m_db.exec(mode == Mode::immediate ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
}

Transaction::~Transaction() {
  if (m_open) sqlite3_exec(m_db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  m_db.exec("COMMIT");
  m_open = false;
}

}  // namespace jamflow::store::detail
