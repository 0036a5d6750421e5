// Keeps a job's lease alive from a wall-clock timer thread, independent of the simulation: a
// slow step (or a long neighbour-list rebuild) never lets the lease expire. Every interval it
// sends the latest progress the run published; while the worker prepares the family it also
// renews the family's preparation lock. An unreachable queue skips a beat (the run goes on);
// a verdict other than proceed is kept for the run to read at its next progress tick.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "queue/job_queue.hpp"

namespace jamflow::worker {

class LeaseKeeper {
 public:
  // Starts the thread; the first heartbeat comes after one interval.
  LeaseKeeper(JobQueue& queue, const JobLease& lease, std::int64_t worker_id, double lease_seconds,
              double interval_seconds);
  // Stops and joins the thread.
  ~LeaseKeeper();
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;

  // The progress (JSON text) the next heartbeat sends.
  void publish(std::string progress_json);
  // While true, each beat also renews the family's preparation lock.
  void set_preparing(bool preparing) { m_preparing = preparing; }
  // proceed until the queue said otherwise.
  LeaseVerdict verdict() const { return m_verdict.load(); }
  // Heartbeats that could not reach the queue so far.
  int missed_beats() const { return m_missed.load(); }

 private:
  void loop();
  void beat(const std::string& progress);

  JobQueue& m_queue;
  const JobLease& m_lease;
  std::int64_t m_worker_id;
  double m_lease_seconds, m_interval_seconds;
  std::mutex m_mutex;
  std::condition_variable m_wake;
  bool m_stop = false;
  std::string m_progress = "{}";
  std::atomic<bool> m_preparing{false};
  std::atomic<LeaseVerdict> m_verdict{LeaseVerdict::proceed};
  std::atomic<int> m_missed{0};
  std::thread m_thread;  // last: started once every member above exists
};

}  // namespace jamflow::worker
