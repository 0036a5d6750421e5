// The store's pool of read-only connections (see reader_pool.hpp).
#include "reader_pool.hpp"

namespace jamflow::store::detail {

ReaderPool::ReaderPool(std::string path, common::FileIdentity writers_file, int busy_timeout_ms, std::size_t max_idle)
    : m_path(std::move(path)), m_writers_file(std::move(writers_file)), m_busy_timeout_ms(busy_timeout_ms),
      m_max_idle(max_idle) {}

std::optional<ReaderPool::Borrowed> ReaderPool::borrow() {
  {
    std::lock_guard lock(m_mutex);
    if (!m_idle.empty()) {
      Database db = std::move(m_idle.back());
      m_idle.pop_back();
      return Borrowed(*this, std::move(db));
    }
  }
  std::optional<Database> db = open_on_writers_file();
  if (!db) return std::nullopt;
  return Borrowed(*this, std::move(*db));
}

std::optional<Database> ReaderPool::open_on_writers_file() const {
  if (m_writers_file.changed()) return std::nullopt;  // do not even open what is there now
  Database db = Database::open_read_only(m_path, m_busy_timeout_ms);
  // Opening reads nothing yet (the pages, -wal and -shm come with the first statement), so a
  // connection to the wrong file is closed here before it read anything. The two checks together:
  // this connection's file is the one at the path, and the path still names the writer's file
  // (which the writer holds open, so its inode cannot have been reused).
  if (db.file_has_moved() || m_writers_file.changed()) return std::nullopt;
  return db;
}

void ReaderPool::give_back(Database db) {
  if (!db.holds_no_snapshot()) return;  // closes here: it must not carry a snapshot into the next read
  std::lock_guard lock(m_mutex);
  if (m_idle.size() < m_max_idle) m_idle.push_back(std::move(db));
  // else: db closes here (more readers ran at once than are kept idle)
}

ReaderPool::Borrowed::~Borrowed() {
  if (m_db) m_pool->give_back(std::move(*m_db));
}

}  // namespace jamflow::store::detail
