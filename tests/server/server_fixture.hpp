// The fixture of the jamflow-server integration tests: an in-process server on an ephemeral port
// over a real SQLite store, results written through the store's worker API (the synthetic
// material below) or by the real kernel in this process, and the HTTP helpers.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <thread>
#include <tuple>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "in_process_server.hpp"
#include "jamflow/analysis/analysis.hpp"
#include "jamflow/http/server.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::test {

using nlohmann::json;
namespace ja = jamflow::analysis;
namespace jh = jamflow::http;
namespace fs = std::filesystem;

// The synthetic material: Pi = B (phi0 - phi_c), f_c from Eq:fc with mu_s, and
// Q = alpha H^2 sqrt(dphi) (f/f_c - 1)^2 above f_c (the paper's scaling form).
inline constexpr double k_B = 0.4, k_phi_c = 0.843, k_mu_s = 0.1, k_alpha = 0.05;

inline double model_Pi(double phi0) { return phi0 > k_phi_c ? k_B * (phi0 - k_phi_c) : 0.0; }
inline double model_fc(double phi0, double H) { return ja::continuum_fc(k_mu_s, model_Pi(phi0), phi0, H); }
inline double model_Q(double phi0, double H, double f) {
  if (phi0 <= k_phi_c) return 1e4 * f * H * H;  // no jamming below phi_c: flows at any force
  const double fc = model_fc(phi0, H);
  if (f <= fc) return 0.0;
  return k_alpha * H * H * std::sqrt(phi0 - k_phi_c) * (f / fc - 1.0) * (f / fc - 1.0);
}

inline json synthetic_result(const json& scene) {
  const double phi0 = scene.at("phi0"), H = scene.at("H"), f = scene.at("f");
  const double Q = f > 0.0 ? model_Q(phi0, H, f) : 0.0;
  const double Pi = model_Pi(phi0);
  return {{"status", Q > 0.0 ? "flowing" : "jammed"},
          {"N", 1000},
          {"phi0", phi0},
          {"Q", Q},
          {"Q_err", 0.01 * Q},
          {"Q_threshold", ja::flux_threshold(H)},
          {"plate_pressure", Pi + 1e-7},
          {"plate_pressure_err", 1e-6},
          {"virial_pressure", Pi},
          {"relaxed", {{"plate_pressure", Pi}, {"virial_pressure", Pi}, {"converged", true}}},
          {"steps", 100},
          {"sim_time", 5.0},
          {"particle_steps", 1000},
          {"wall_seconds", 0.01},
          {"stop_reason", "steady"}};
}

class ServerFixture : public ::testing::Test {
 protected:
  void start(std::optional<std::string> token = std::nullopt, std::int64_t max_jobs = 10000,
             std::chrono::milliseconds poll = std::chrono::milliseconds(0)) {
    m_instance =
        std::make_unique<jamflow::test::InProcessServer>("jamflow_server_test", [&](jh::ServerOptions& options) {
          options.token = std::move(token);
          options.max_jobs_per_sweep = max_jobs;
          options.search_poll = poll;
        });
    m_server = &m_instance->server();
    m_port = m_instance->port();
  }
  void TearDown() override { m_instance.reset(); }
  httplib::Client client() const { return m_instance->client(); }
  jamflow::store::JobStore& store() { return m_server->job_store(); }

  // Completes every queued job with the synthetic model; returns how many.
  int work_all() {
    return work_all_with([](const json&, json&) {});
  }
  // The same, with `edit(scene, result)` changing each synthetic result before it is stored.
  int work_all_with(const std::function<void(const json& scene, json& result)>& edit) {
    auto& s = store();
    if (m_worker == 0) m_worker = s.register_worker("test", ::getpid());
    int n = 0;
    while (auto lease = s.claim(m_worker, 60.0)) {
      const json scene = json::parse(lease->scene_json);
      json result = synthetic_result(scene);
      edit(scene, result);
      EXPECT_EQ(s.complete(lease->job_id, lease->token, result.dump()), jamflow::store::WriteOutcome::applied);
      ++n;
    }
    return n;
  }

  // Runs every queued job through the real kernel, in this process; returns how many.
  int simulate_all() {
    auto& s = store();
    if (m_worker == 0) m_worker = s.register_worker("test", ::getpid());
    int n = 0;
    while (auto lease = s.claim(m_worker, 600.0)) {
      jamflow::Simulation simulation(jamflow::parse_scene_text(lease->scene_json));
      simulation.run();
      EXPECT_EQ(s.complete(lease->job_id, lease->token, simulation.result().dump()),
                jamflow::store::WriteOutcome::applied);
      ++n;
    }
    return n;
  }

  // How much is in the database, to check that refused requests change nothing.
  std::pair<std::size_t, std::int64_t> footprint() {
    return {store().list_sweeps().size(), store().metrics().jobs.total()};
  }

  std::int64_t post_sweep(const json& body, int expected_status = 201) {
    auto res = client().Post("/v1/sweeps", body.dump(), "application/json");
    EXPECT_TRUE(res);
    if (!res) return 0;
    EXPECT_EQ(res->status, expected_status) << res->body;
    const auto doc = json::parse(res->body);
    return doc.contains("id") ? doc.at("id").get<std::int64_t>() : 0;
  }

  json get_json(const std::string& path, int expected_status = 200) {
    auto res = client().Get(path);
    EXPECT_TRUE(res);
    if (!res) return json();
    EXPECT_EQ(res->status, expected_status) << path << ": " << res->body;
    return json::parse(res->body);
  }

  std::unique_ptr<jamflow::test::InProcessServer> m_instance;
  jamflow::http::ApiServer* m_server = nullptr;  // m_instance's
  int m_port = 0;
  std::int64_t m_worker = 0;
};

inline json grid_request() {
  return {
      {"name", "grid"}, {"phi0", {0.85, 0.86}}, {"H", {100, 200}}, {"f", {0, 1e-5, 2e-5}}, {"defaults", {{"L", 20}}}};
}

}  // namespace jamflow::test
