// The driver of every live fc_search: a thread that, every poll interval, submits each search's
// next round as its results arrive (docs/api.md, "fc_search").
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::search {

// The classify stop rule with the steady rule's rel_tol of the request's defaults (its
// fallback); a fixed rule the request asked for is kept (a fixed run has nothing to settle).
nlohmann::json classify_stop(const nlohmann::json& defaults);

// /fc's "search" object of an fc_search (or a stored bisection record) from its jobs, as the driver would see
// it with no free worker; particle_steps_used is the store's count of the group
// (JobStore::computed_particle_steps: the one rule, which /v1/sweeps shows too).
nlohmann::json search_report(const sweep::FcSearchRequest& request, const std::vector<sweep::JobPoint>& points,
                             bool cancelled, std::int64_t particle_steps_used);

// One thread that, every poll interval, advances every live fc_search sweep by one step.
class FcSearchDriver {
 public:
  // poll of zero: no thread; call pass() yourself.
  FcSearchDriver(store::JobStore& store, std::chrono::milliseconds poll);
  ~FcSearchDriver();
  FcSearchDriver(const FcSearchDriver&) = delete;
  FcSearchDriver& operator=(const FcSearchDriver&) = delete;

  // Looks at every live search once and submits the next forces; returns how many jobs it
  // submitted. Safe to call from any thread (passes are serialised).
  std::int64_t pass();
  void stop();
  // Runs f while no pass runs (so a cancel cannot race a submission).
  template <class F> void exclusive(F&& f) {
    std::lock_guard guard(m_pass_mutex);
    f();
  }

 private:
  std::int64_t advance(const store::SweepInfo& root);
  void loop();
  store::JobStore& m_store;
  std::chrono::milliseconds m_poll;
  std::mutex m_pass_mutex;
  std::set<std::int64_t> m_finished;                 // searches no longer running; guarded by m_pass_mutex
  std::map<std::int64_t, std::string> m_last_error;  // per search that could not advance; guarded by m_pass_mutex
  // What each search's last evaluation saw (free workers, its sweeps' last events): it is not
  // evaluated again until that changes. Guarded by m_pass_mutex.
  std::map<std::int64_t, std::vector<std::int64_t>> m_seen;
  // The store's change stamp at the last pass that found nothing to do with no worker alive.
  std::optional<store::JobStore::ChangeStamp> m_idle_at;
  // Workers alive and not busy (negative while jobs wait), for advance; guarded by m_pass_mutex.
  std::int64_t m_free_workers = 0;
  std::mutex m_wake_mutex;
  std::condition_variable m_wake;
  bool m_stopping = false;
  std::thread m_thread;
};

}  // namespace jamflow::search
