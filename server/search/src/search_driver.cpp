// The driver of every live fc_search: one thread that, each poll, evaluates the searches whose
// jobs changed and submits their next round as a child sweep (docs/api.md, "fc_search").
#include "jamflow/search/search_driver.hpp"

#include <algorithm>
#include <utility>

#include "jamflow/common/log.hpp"
#include "jamflow/search/f50_search.hpp"

namespace jamflow::search {

namespace {

// A search's next round as a child sweep of `root` (its scenes and request filled by the caller).
store::SweepSubmission child_round(const store::SweepInfo& root, const nlohmann::json& request_doc) {
  store::SweepSubmission next;
  next.name = root.name + "/fc_search";
  next.priority = root.priority;
  next.parent_id = root.id;
  if (request_doc.contains("max_attempts")) next.max_attempts = request_doc.at("max_attempts").get<int>();
  return next;
}

// Workers alive and not busy with a queued or running job (may be negative while jobs wait).
std::int64_t idle_workers(const store::Metrics& metrics) {
  return metrics.workers_alive - metrics.jobs.running - metrics.jobs.queued;
}

}  // namespace

nlohmann::json classify_stop(const nlohmann::json& defaults) {
  nlohmann::json stop = {{"rule", "classify"}};
  if (defaults.contains("stop") && defaults.at("stop").is_object()) {
    const auto& given = defaults.at("stop");
    if (given.value("rule", std::string()) == "fixed") return given;
    if (given.contains("rel_tol")) stop["rel_tol"] = given.at("rel_tol");
  }
  return stop;
}

nlohmann::json search_report(const sweep::FcSearchRequest& request, const std::vector<sweep::JobPoint>& points,
                             bool cancelled, std::int64_t particle_steps_used) {
  return f50_search_json(evaluate_f50_search(request, points, cancelled, 0), particle_steps_used);
}

FcSearchDriver::FcSearchDriver(store::JobStore& store, std::chrono::milliseconds poll) : m_store(store), m_poll(poll) {
  if (m_poll.count() > 0) m_thread = std::thread([this] { loop(); });
}

FcSearchDriver::~FcSearchDriver() { stop(); }

void FcSearchDriver::stop() {
  {
    std::lock_guard lock(m_wake_mutex);
    m_stopping = true;
  }
  m_wake.notify_all();
  if (m_thread.joinable()) m_thread.join();
}

void FcSearchDriver::loop() {
  std::unique_lock lock(m_wake_mutex);
  while (!m_stopping) {
    lock.unlock();
    try {
      pass();
    } catch (const std::exception& e) {
      // A busy database or a damaged row: say so, and try again on the next pass.
      common::log_error("jamflow-server: fc_search pass failed: %s", e.what());
    }
    lock.lock();
    m_wake.wait_for(lock, m_poll, [this] { return m_stopping; });
  }
}

// One step of one search sweep: evaluate it, submit the round every series' design asks for as
// a child sweep; returns the scenes submitted.
std::int64_t FcSearchDriver::advance(const store::SweepInfo& root) {
  const auto request_doc = nlohmann::json::parse(root.request_json, nullptr, false);
  const auto request = sweep::stored_fc_search(request_doc);
  // Not a search, or a record of the removed bisection method: its runs answer /fc, and it
  // takes no new run (its one seed has no fresh sample to give).
  if (!request || request->bisection_record) {
    m_finished.insert(root.id);
    return 0;
  }
  const auto group = sweep::load_group(m_store, root.id);
  if (!group) return 0;
  // Workers alive and not busy; a series with nothing in flight runs one even when none is free.
  const std::int64_t free_workers = std::max<std::int64_t>(0, m_free_workers);
  const F50SearchState state =
      evaluate_f50_search(*request, sweep::load_points(m_store, *group), root.cancelled_at.has_value(), free_workers);
  if (state.state != "running") {
    m_finished.insert(root.id);
    return 0;
  }
  store::SweepSubmission next = child_round(root, request_doc);
  nlohmann::json defaults = request_doc.value("defaults", nlohmann::json::object());
  if (request->classify) defaults["stop"] = classify_stop(defaults);
  nlohmann::json forces = nlohmann::json::array();
  for (const auto& s : state.series) {
    if (s.state != "run") continue;
    for (const auto& [f, seed] : s.round.runs) {
      next.scenes.push_back(sweep::make_scene(defaults, s.phi0, s.H, f, seed));
      forces.push_back({{"phi0", s.phi0}, {"H", s.H}, {"f", f}, {"seed", seed}});
    }
  }
  if (next.scenes.empty()) return 0;
  next.request_json = nlohmann::json{{"forces", forces}}.dump();
  (void)m_store.submit_sweep(next);
  return static_cast<std::int64_t>(next.scenes.size());
}

std::int64_t FcSearchDriver::pass() {
  std::lock_guard guard(m_pass_mutex);
  std::int64_t submitted = 0;
  // Nothing committed since an idle pass, and no live worker that could age out of
  // workers_alive meanwhile: no search can have changed, and nothing is read.
  const store::JobStore::ChangeStamp changes = m_store.change_stamp();
  if (m_idle_at == changes) return 0;
  // The free workers, counted from one metrics() (a scan of the jobs) per pass, not per search.
  const auto count_free_workers = [this] {
    const store::Metrics metrics = m_store.metrics();
    m_free_workers = idle_workers(metrics);
    return metrics.workers_alive;
  };
  bool idle = count_free_workers() == 0;
  for (const auto& group : sweep::sweep_groups(m_store.list_sweeps())) {
    const auto& root = group.root;
    if (m_finished.contains(root.id)) continue;
    // A search is evaluated again only once one of its jobs or sweeps changed (a new history
    // event, a new child, a cancellation) or the free workers did.
    // (Free workers as the searches read them: none while every worker is busy, however many wait.)
    std::vector<std::int64_t> seen{std::max<std::int64_t>(0, m_free_workers), root.cancelled_at ? 1 : 0,
                                   root.last_event_id};
    for (const auto& child : group.children) {
      seen.insert(seen.end(), {child.id, child.last_event_id, child.cancelled_at ? 1 : 0});
    }
    if (const auto last = m_seen.find(root.id); last != m_seen.end() && last->second == seen) continue;
    // One search that cannot advance (a scene its step made refused, a damaged row) is logged
    // and tried again on the next pass; the searches after it still advance.
    try {
      const std::int64_t jobs = advance(root);
      submitted += jobs;
      m_last_error.erase(root.id);
      if (jobs == 0) m_seen[root.id] = std::move(seen);
      if (jobs > 0) count_free_workers();  // its jobs are queued now
    } catch (const std::exception& e) {
      idle = false;
      // Logged when it first happens or changes, not on every poll.
      std::string& last = m_last_error[root.id];
      if (last != e.what()) {
        last = e.what();
        common::log_error("jamflow-server: fc_search sweep %lld could not advance (tried again every pass): %s",
                          static_cast<long long>(root.id), e.what());
      }
    }
  }
  if (idle && submitted == 0)
    m_idle_at = changes;
  else
    m_idle_at.reset();
  return submitted;
}

}  // namespace jamflow::search
