// The heartbeat thread of one claimed job (see lease_keeper.hpp).
#include "lease_keeper.hpp"

#include <chrono>
#include <cstdio>

#include "log_line.hpp"

namespace jamflow::worker {

LeaseKeeper::LeaseKeeper(JobQueue& queue, const JobLease& lease, std::int64_t worker_id, double lease_seconds,
                         double interval_seconds)
    : m_queue(queue), m_lease(lease), m_worker_id(worker_id), m_lease_seconds(lease_seconds),
      m_interval_seconds(interval_seconds), m_thread([this] { loop(); }) {}

LeaseKeeper::~LeaseKeeper() {
  {
    std::lock_guard lock(m_mutex);
    m_stop = true;
  }
  m_wake.notify_all();
  m_thread.join();
}

void LeaseKeeper::publish(std::string progress_json) {
  std::lock_guard lock(m_mutex);
  m_progress = std::move(progress_json);
}

void LeaseKeeper::loop() {
  std::unique_lock lock(m_mutex);
  const auto interval = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(m_interval_seconds));
  while (!m_stop && m_verdict.load() == LeaseVerdict::proceed) {
    if (m_wake.wait_for(lock, interval, [this] { return m_stop; })) break;
    const std::string progress = m_progress;
    lock.unlock();
    beat(progress);
    lock.lock();
  }
}

void LeaseKeeper::beat(const std::string& progress) {
  try {
    const LeaseVerdict verdict = m_queue.heartbeat(m_lease, progress, m_lease_seconds);
    if (m_preparing.load() && verdict == LeaseVerdict::proceed) {
      m_queue.claim_preparation(m_lease, m_worker_id, m_lease_seconds);
    }
    m_verdict = verdict;
    m_missed = 0;
  } catch (const QueueUnavailable& error) {
    ++m_missed;
    log_warn("worker=%lld job=%lld: heartbeat missed (%d in a row), the run goes on: %s",
             static_cast<long long>(m_worker_id), static_cast<long long>(m_lease.job_id), m_missed.load(),
             error.what());
  } catch (const std::exception& error) {
    ++m_missed;
    log_warn("worker=%lld job=%lld: heartbeat error, the run goes on: %s", static_cast<long long>(m_worker_id),
             static_cast<long long>(m_lease.job_id), error.what());
  }
}

}  // namespace jamflow::worker
