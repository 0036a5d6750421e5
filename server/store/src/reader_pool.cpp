// The store's pool of read-only connections (see reader_pool.hpp).
#include "reader_pool.hpp"

namespace jamflow::store::detail {

ReaderPool::ReaderPool(std::string path, int busy_timeout_ms, std::size_t max_idle)
    : m_path(std::move(path)), m_busy_timeout_ms(busy_timeout_ms), m_max_idle(max_idle) {}

ReaderPool::Borrowed ReaderPool::borrow() {
  {
    std::lock_guard lock(m_mutex);
    if (!m_idle.empty()) {
      Database db = std::move(m_idle.back());
      m_idle.pop_back();
      return Borrowed(*this, std::move(db));
    }
  }
  return Borrowed(*this, Database::open_read_only(m_path, m_busy_timeout_ms));
}

void ReaderPool::give_back(Database db) {
  std::lock_guard lock(m_mutex);
  if (m_idle.size() < m_max_idle) m_idle.push_back(std::move(db));
  // else: db closes here (more readers ran at once than are kept idle)
}

ReaderPool::Borrowed::~Borrowed() {
  if (m_db) m_pool->give_back(std::move(*m_db));
}

}  // namespace jamflow::store::detail
