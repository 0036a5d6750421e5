// The shared table of lent cores (see core_share.hpp).
#include "core_share.hpp"

#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>

namespace jamflow::worker {

namespace {
constexpr std::int32_t k_free = -1;
}

// holder[k]: the slot that runs threads on core k, or k_free. wanted[k]: slot k claimed a job
// and asks for its core back.
struct CoreShare::Table {
  std::atomic<std::int32_t> holder[k_max_slots];
  std::atomic<std::int32_t> wanted[k_max_slots];
};

static_assert(std::atomic<std::int32_t>::is_always_lock_free, "the table is shared between processes");

CoreShare::CoreShare(int slots) : m_slots(slots), m_bytes(sizeof(Table)) {
  if (slots < 1 || slots > k_max_slots) {
    throw std::invalid_argument("CoreShare: slots must be in [1, " + std::to_string(k_max_slots) + "], got " +
                                std::to_string(slots));
  }
  void* memory = ::mmap(nullptr, m_bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (memory == MAP_FAILED) {
    throw std::runtime_error(std::string("cannot map the shared core table: ") + std::strerror(errno));
  }
  m_table = new (memory) Table;
  for (int k = 0; k < k_max_slots; ++k) {
    m_table->holder[k].store(k_free);
    m_table->wanted[k].store(0);
  }
}

CoreShare::~CoreShare() {
  if (m_table != nullptr) ::munmap(m_table, m_bytes);
}

bool CoreShare::take_own(int slot, std::chrono::milliseconds patience) {
  const auto until = std::chrono::steady_clock::now() + patience;
  m_table->wanted[slot].store(1);
  bool taken = false;
  while (true) {
    std::int32_t expected = k_free;
    if (m_table->holder[slot].compare_exchange_strong(expected, slot) || expected == slot) {
      taken = true;
      break;
    }
    if (std::chrono::steady_clock::now() >= until) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  m_table->wanted[slot].store(0);
  return taken;
}

int CoreShare::rebalance(int slot) {
  int held = 0;
  for (int k = 0; k < m_slots; ++k) {
    std::int32_t expected = k_free;
    if (k == slot) {
      // Still lent out (take_own ran out of patience): keep asking until it comes back.
      const bool own = m_table->holder[k].compare_exchange_strong(expected, slot) || expected == slot;
      m_table->wanted[k].store(own ? 0 : 1);
    } else if (m_table->holder[k].load() == slot && m_table->wanted[k].load() != 0) {
      expected = slot;
      m_table->holder[k].compare_exchange_strong(expected, k_free);  // the owner's job comes first
    } else if (m_table->wanted[k].load() == 0) {
      m_table->holder[k].compare_exchange_strong(expected, slot);  // free and not asked for
    }
    if (m_table->holder[k].load() == slot) ++held;
  }
  return held > 0 ? held : 1;
}

void CoreShare::return_borrowed(int slot) {
  for (int k = 0; k < m_slots; ++k) {
    if (k == slot) continue;
    std::int32_t expected = slot;
    m_table->holder[k].compare_exchange_strong(expected, k_free);
  }
}

void CoreShare::release_all(int slot) {
  for (int k = 0; k < m_slots; ++k) {
    std::int32_t expected = slot;
    m_table->holder[k].compare_exchange_strong(expected, k_free);
  }
  m_table->wanted[slot].store(0);  // without a job it asks for nothing (take_own ran out of patience)
}

void CoreShare::forget(int slot) { release_all(slot); }

int CoreShare::holder(int core) const { return m_table->holder[core].load(); }

CoreLease::CoreLease(CoreShare* share, int slot, std::chrono::milliseconds patience) : m_share(share), m_slot(slot) {
  if (m_share != nullptr) m_share->take_own(m_slot, patience);
}

CoreLease::~CoreLease() {
  if (m_share != nullptr) m_share->release_all(m_slot);
}

}  // namespace jamflow::worker
