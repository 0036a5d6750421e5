// The cores of one supervisor's worker processes, lent to whichever of them runs a job.
//
// `jamflow-worker work --procs P` owns P cores, one per process. An f_c search bisects one force
// at a time, so most of the time one process runs a job and the others wait on an empty queue.
// A running process borrows the cores of siblings that have no job and runs the kernel on more
// threads; a sibling that claims a job asks for its core back and gets it at the borrower's next
// rebalance (a fraction of a second). The kernel's result does not depend on its thread count
// (Checkpoint.ThreadCountDoesNotChangeTheResult), so lending changes wall time only.
//
// The table lives in anonymous shared memory that the supervisor maps before it forks: no file,
// nothing another user on the node can reach. Every entry is a lock-free atomic; a process that
// dies holding cores is forgotten by the supervisor, which reaps it.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>

namespace jamflow::worker {

class CoreShare {
 public:
  static constexpr int k_max_slots = 1024;  // --procs' limit
  // Maps the table for `slots` worker processes (1..k_max_slots), every core free.
  explicit CoreShare(int slots);
  ~CoreShare();
  CoreShare(const CoreShare&) = delete;
  CoreShare& operator=(const CoreShare&) = delete;

  int slots() const { return m_slots; }

  // Process `slot` is about to run a job: it asks for its own core and waits until a borrower
  // hands it back, at most `patience`; false when it did not come in time (the job then runs on
  // one thread anyway, and rebalance() takes the core as soon as it is free).
  bool take_own(int slot, std::chrono::milliseconds patience);
  // While a job runs: hands back borrowed cores whose owner asked for them, takes the own core if
  // free, borrows the cores of siblings without a job. Returns the cores `slot` now holds (at
  // least 1: a job always runs on at least one thread).
  int rebalance(int slot);
  // The job's run is over: every borrowed core goes back, the own core stays.
  void return_borrowed(int slot);
  // The process has no job: every core it holds goes back, its own included, and it no longer
  // asks for its core.
  void release_all(int slot);
  // The supervisor reaped process `slot`: what it held is free, and it asks for nothing.
  void forget(int slot);

  // For tests and logs: the slot holding core k, or -1 when free.
  int holder(int core) const;

 private:
  struct Table;
  Table* m_table = nullptr;
  int m_slots = 0;
  std::size_t m_bytes = 0;
};

// RAII: the own core of one process for the length of one job (take_own .. release_all).
class CoreLease {
 public:
  CoreLease(CoreShare* share, int slot, std::chrono::milliseconds patience);
  ~CoreLease();
  CoreLease(const CoreLease&) = delete;
  CoreLease& operator=(const CoreLease&) = delete;

 private:
  CoreShare* m_share;
  int m_slot;
};

}  // namespace jamflow::worker
