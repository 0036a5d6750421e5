// Integration tests of the continuum endpoints: POST /v1/continuum against the solver and the
// paper's asymptotics, and GET /v1/sweeps/{id}/continuum fitting results made by the model.
#include <unistd.h>

#include <httplib.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "in_process_server.hpp"
#include "jamflow/analysis/analysis.hpp"
#include "jamflow/http/server.hpp"
#include "jamflow/store/job_store.hpp"

namespace {

using nlohmann::json;
namespace ja = jamflow::analysis;

// The synthetic material: the continuum model itself with these parameters, Pi measured.
ja::ContinuumParams material() {
  ja::ContinuumParams p;
  p.mu_s = 0.11;
  p.mu_2 = 0.3;
  p.I_0 = 0.25;
  p.B = 0.5;
  p.phi_c = 0.8;
  return p;
}

// A result as a worker would write it, from the model: Q with 2 % noise, profiles on unit bins.
// slip: a uniform wall velocity added to every u, as slip_fraction U_M (Q grows by rho_s phi0 H u_wall).
json model_result(const json& scene, std::mt19937& rng, double slip_fraction = 0.0) {
  const auto p = material();
  const double phi0 = scene.at("phi0"), H = scene.at("H"), f = scene.at("f");
  const ja::ContinuumChannel channel{phi0, H, std::nullopt};
  const double Pi = ja::channel_pressure(p, channel);
  std::normal_distribution<double> gauss(0.0, 1.0);
  json result = {{"phi0", phi0},
                 {"N", 1000},
                 {"plate_pressure", Pi},
                 {"plate_pressure_err", 1e-6},
                 {"relaxed", {{"plate_pressure", Pi}, {"converged", true}}},
                 {"stop_reason", "steady"},
                 {"steps", 100},
                 {"sim_time", 5.0},
                 {"particle_steps", 1000},
                 {"wall_seconds", 0.01}};
  if (f == 0.0) {
    result["status"] = "jammed";
    result["Q"] = 0.0;
    result["Q_err"] = 0.0;
    return result;
  }
  const auto s = ja::solve_continuum(p, channel, f);
  const double u_wall = slip_fraction * s.U_M;
  const double Q = (s.Q + p.rho_s * phi0 * H * u_wall) * (1.0 + 0.02 * gauss(rng));
  result["status"] = Q > ja::flux_threshold(H) ? "flowing" : "jammed";
  result["Q"] = Q;
  result["Q_err"] = 0.02 * s.Q;
  json z = json::array(), u = json::array(), sxz = json::array(), szz = json::array();
  for (int i = 0; i < static_cast<int>(H); ++i) {
    const double zi = -0.5 * H + 0.5 + i;
    // Interpolate the solver's profile at the bin centre.
    std::size_t k = 1;
    while (k + 1 < s.z.size() && s.z[k] < zi) ++k;
    const double t = (zi - s.z[k - 1]) / (s.z[k] - s.z[k - 1]);
    z.push_back(zi);
    u.push_back(u_wall + s.u[k - 1] + t * (s.u[k] - s.u[k - 1]));
    sxz.push_back((s.sigma[k - 1] + t * (s.sigma[k] - s.sigma[k - 1])) * (1.0 + 0.01 * gauss(rng)));
    szz.push_back(s.P_b);
  }
  result["velocity_profile"] = {{"z", z}, {"u", u}};
  result["stress_profile"] = {{"z", z}, {"sigma_xz", sxz}, {"sigma_zz", szz}};
  return result;
}

class ContinuumApi : public ::testing::Test {
 protected:
  void SetUp() override {
    m_instance = std::make_unique<jamflow::test::InProcessServer>(
        "jamflow_continuum_test",
        [](jamflow::http::ServerOptions& options) { options.search_poll = std::chrono::milliseconds(0); });
    m_server = &m_instance->server();
  }
  void TearDown() override { m_instance.reset(); }
  httplib::Client client() const { return m_instance->client(60); }
  std::pair<int, json> post(const std::string& path, const std::string& body) {
    auto res = client().Post(path, body, "application/json");
    EXPECT_TRUE(res);
    if (!res) return {0, json()};
    return {res->status, json::parse(res->body)};
  }
  std::pair<int, json> get(const std::string& path) {
    auto res = client().Get(path);
    EXPECT_TRUE(res);
    if (!res) return {0, json()};
    return {res->status, json::parse(res->body)};
  }
  void work_all(double slip_fraction = 0.0) {
    auto& s = m_server->job_store();
    const auto worker = s.register_worker("test", ::getpid());
    std::mt19937 rng(7);
    while (auto lease = s.claim(worker, 60.0)) {
      const json result = model_result(json::parse(lease->scene_json), rng, slip_fraction);
      EXPECT_EQ(s.complete(lease->job_id, lease->token, result.dump()), jamflow::store::WriteOutcome::applied);
    }
  }
  std::unique_ptr<jamflow::test::InProcessServer> m_instance;
  jamflow::http::ApiServer* m_server = nullptr;  // m_instance's
};

json paper_model(double f) {
  return {{"mu_s", 0.1},    {"mu_2", 0.3},  {"I_0", 0.3}, {"B", 0.4},
          {"phi_c", 0.843}, {"phi0", 0.85}, {"H", 200},   {"f", f}};
}

// The top-level keys of a body are exactly the schema definition's required keys.
void expect_schema_keys(const json& body, const std::string& definition) {
  std::ifstream in(std::string(JAMFLOW_SOURCE_DIR) + "/schema/continuum.schema.json");
  ASSERT_TRUE(in);
  const json schema = json::parse(in);
  const auto& required = schema.at("$defs").at(definition).at("required");
  std::set<std::string> want(required.begin(), required.end()), have;
  for (const auto& [key, value] : body.items()) have.insert(key);
  EXPECT_EQ(have, want) << definition;
}

double paper_fc() { return 2.0 * 0.1 * 0.4 * (0.85 - 0.843) / (ja::k_rho_s * 0.85 * 200.0); }

}  // namespace

TEST_F(ContinuumApi, ModelAtOnePercentAboveFcMatchesAsymptotics) {
  const double f = paper_fc() * 1.01;
  const auto [status, body] = post("/v1/continuum", paper_model(f).dump());
  ASSERT_EQ(status, 200) << body.dump();
  EXPECT_NEAR(body.at("f_c").get<double>(), paper_fc(), 1e-12 * paper_fc());
  EXPECT_NEAR(body.at("eps").get<double>(), 0.01, 1e-9);
  EXPECT_TRUE(body.at("flowing").get<bool>());
  const double U = body.at("U_M"), Q = body.at("Q");
  const double U_asym = body.at("asymptotic").at("U_M"), Q_asym = body.at("asymptotic").at("Q");
  EXPECT_GT(U, 0.0);
  EXPECT_LT(std::abs(U / U_asym - 1.0), 0.02);
  EXPECT_LT(std::abs(Q / Q_asym - 1.0), 0.02);
  // Defaults: rho_s = 4/pi, d = (1 + 1.4)/2.
  EXPECT_DOUBLE_EQ(body.at("params").at("rho_s").get<double>(), ja::k_rho_s);
  EXPECT_DOUBLE_EQ(body.at("params").at("d").get<double>(), 1.2);
  // The profile: symmetric, zero at the plates, U_M in the plug.
  const auto& z = body.at("z");
  const auto& u = body.at("u");
  ASSERT_EQ(z.size(), u.size());
  ASSERT_GT(z.size(), 50u);
  EXPECT_DOUBLE_EQ(z.front().get<double>(), -100.0);
  EXPECT_DOUBLE_EQ(z.back().get<double>(), 100.0);
  EXPECT_EQ(u.front().get<double>(), 0.0);
  EXPECT_EQ(u.back().get<double>(), 0.0);
  for (std::size_t i = 0; i < u.size(); ++i) EXPECT_DOUBLE_EQ(u[i].get<double>(), u[u.size() - 1 - i].get<double>());
  EXPECT_NEAR(body.at("plug_half_width").get<double>(), 100.0 - 100.0 * 0.01 / 1.01, 1e-9);
  expect_schema_keys(body, "model");
}

TEST_F(ContinuumApi, ModelBelowFcIsJammed) {
  const auto [status, body] = post("/v1/continuum", paper_model(0.5 * paper_fc()).dump());
  ASSERT_EQ(status, 200);
  EXPECT_FALSE(body.at("flowing").get<bool>());
  EXPECT_EQ(body.at("Q").get<double>(), 0.0);
  for (const auto& u : body.at("u")) EXPECT_EQ(u.get<double>(), 0.0);
}

TEST_F(ContinuumApi, ModelRefusesBadInputNamingTheField) {
  auto expect = [&](const json& body, int code, const std::string& field, const std::string& start) {
    const auto [status, answer] = post("/v1/continuum", body.dump());
    EXPECT_EQ(status, code) << answer.dump();
    EXPECT_EQ(answer.at("field"), field) << answer.dump();
    EXPECT_EQ(answer.at("error").get<std::string>().rfind(start, 0), 0u) << answer.dump();
  };
  auto body = paper_model(1e-5);
  body["mu_2"] = 0.05;
  expect(body, 400, "mu_2", "mu_2 must be in (0.1, 10]");
  body = paper_model(1e-5);
  body["phi0"] = 0.8;
  expect(body, 400, "phi0", "phi0 must be in (0.843, 1)");
  body = paper_model(1e-5);
  body.erase("H");
  expect(body, 400, "H", "H is required");
  body = paper_model(1e-5);
  body["seed"] = 3;
  expect(body, 400, "seed", "unknown field 'seed'");
  body = paper_model(1e-5);
  body["f"] = "big";
  expect(body, 400, "f", "f must be a number");
  // No steady flow once mu reaches mu_2 at the plates: f >= f_c mu_2/mu_s.
  expect(paper_model(paper_fc() * 3.5), 422, "f", "no steady flow");
  const auto [status, answer] = post("/v1/continuum", "{\"mu_s\": ");
  EXPECT_EQ(status, 400);
  EXPECT_NE(answer.at("error").get<std::string>().find("malformed JSON"), std::string::npos);
  // GET is not allowed on the model.
  auto res = client().Get("/v1/continuum");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 405);
}

TEST_F(ContinuumApi, SweepFitRecoversTheMaterialAndPredictsQ) {
  const auto p = material();
  const double phi0 = 0.85, H = 40.0;
  const double fc = ja::continuum_critical_force(p, {phi0, H, std::nullopt});
  json forces = json::array({0.0});
  for (double r : {0.9, 1.1, 1.3, 1.6, 1.9, 2.2, 2.5}) forces.push_back(r * fc);
  const json sweep = {{"name", "continuum"}, {"phi0", {phi0}}, {"H", {H}}, {"f", forces}, {"defaults", {{"L", 20}}}};
  const auto [submitted, created] = post("/v1/sweeps", sweep.dump());
  ASSERT_EQ(submitted, 201) << created.dump();
  work_all();
  const std::string path = "/v1/sweeps/" + std::to_string(created.at("id").get<int>()) + "/continuum";
  const auto [status, body] = get(path);
  ASSERT_EQ(status, 200) << body.dump();
  const auto& fit = body.at("fit");
  ASSERT_TRUE(fit.at("ok").get<bool>()) << fit.dump();
  EXPECT_TRUE(fit.at("converged").get<bool>());
  EXPECT_GT(fit.at("rheology_points").get<int>(), 10);
  EXPECT_EQ(fit.at("flux_points").get<int>(), 7);
  for (auto [name, truth] : {std::pair{"mu_s", p.mu_s}, std::pair{"mu_2", p.mu_2}, std::pair{"I_0", p.I_0}}) {
    const double value = fit.at(name), err = fit.at(std::string(name) + "_err");
    EXPECT_GT(err, 0.0) << name;
    EXPECT_LT(std::abs(value - truth), 4.0 * err + 0.02 * truth) << name << " " << value << " +- " << err;
  }
  ASSERT_EQ(body.at("series").size(), 1u);
  const auto& series = body.at("series")[0];
  EXPECT_NEAR(series.at("f_c_predicted").get<double>(), fc, 0.05 * fc);
  EXPECT_EQ(series.at("points").size(), 7u);
  EXPECT_GT(series.at("curve").size(), 10u);
  // Predicted Q within 4 times the 2 % noise of every flowing point, 5 % in the RMS.
  for (const auto& row : series.at("points")) {
    if (row.at("status") != "flowing") continue;
    EXPECT_LT(std::abs(row.at("Q_rel_diff").get<double>()), 0.08) << row.dump();
  }
  EXPECT_LT(body.at("Q_rms_rel_diff").get<double>(), 0.05);
  expect_schema_keys(body, "sweep_continuum");
  ASSERT_FALSE(body.at("rheology").empty());
  const auto& point = body.at("rheology")[0];
  for (const char* key : {"job_id", "z", "I", "mu", "mu_model", "p", "shear_rate"})
    EXPECT_TRUE(point.contains(key)) << key;
  // Query checks.
  EXPECT_EQ(get(path + "?use=sideways").first, 400);
  EXPECT_EQ(get(path + "?min_I=-1").second.at("field"), "min_I");
  const auto [flux_status, flux_only] = get(path + "?use=flux");
  ASSERT_EQ(flux_status, 200);
  EXPECT_EQ(flux_only.at("fit").at("rheology_points").get<int>(), 0);
  EXPECT_EQ(get("/v1/sweeps/999/continuum").first, 404);
}

// Wall slip: results whose plug slides on the plates. With ?slip=measured the boundary
// condition is the measured wall velocity and the fit recovers the material; with Eq:BC
// (u = 0 at the plates) the predicted Q misses the slip flux.
TEST_F(ContinuumApi, MeasuredSlipAsBoundaryCondition) {
  const auto p = material();
  const double phi0 = 0.85, H = 40.0;
  const double fc = ja::continuum_critical_force(p, {phi0, H, std::nullopt});
  json forces = json::array({0.0});
  for (double r : {1.1, 1.3, 1.6, 1.9, 2.2, 2.5}) forces.push_back(r * fc);
  const json sweep = {{"name", "slip"}, {"phi0", {phi0}}, {"H", {H}}, {"f", forces}, {"defaults", {{"L", 20}}}};
  const auto [submitted, created] = post("/v1/sweeps", sweep.dump());
  ASSERT_EQ(submitted, 201);
  work_all(0.5);
  const std::string path = "/v1/sweeps/" + std::to_string(created.at("id").get<int>()) + "/continuum";
  const auto [status, body] = get(path + "?slip=measured");
  ASSERT_EQ(status, 200) << body.dump();
  ASSERT_TRUE(body.at("fit").at("ok").get<bool>()) << body.at("fit").dump();
  EXPECT_EQ(body.at("rheology_options").at("slip"), "measured");
  EXPECT_LT(std::abs(body.at("fit").at("mu_s").get<double>() - p.mu_s),
            4.0 * body.at("fit").at("mu_s_err").get<double>() + 0.02 * p.mu_s);
  EXPECT_LT(body.at("Q_rms_rel_diff").get<double>(), 0.05);
  for (const auto& row : body.at("series")[0].at("points")) {
    EXPECT_GT(row.at("u_wall").get<double>(), 0.0);
    EXPECT_NEAR(row.at("Q_slip").get<double>(), p.rho_s * phi0 * H * row.at("u_wall").get<double>(), 1e-12);
  }
  // Eq:BC (the default) cannot carry the slip flux: the rheology points still fit, Q does not.
  const auto [status_none, none] = get(path + "?use=rheology");
  ASSERT_EQ(status_none, 200);
  EXPECT_GT(none.at("Q_rms_rel_diff").get<double>(), 0.2);
  EXPECT_EQ(get(path + "?slip=sideways").second.at("field"), "slip");
}

TEST_F(ContinuumApi, EmptySweepSaysTheFitIsNotPossible) {
  const json sweep = {{"name", "empty"}, {"phi0", {0.85}}, {"H", {40}}, {"f", {1e-4}}, {"defaults", {{"L", 20}}}};
  const auto [submitted, created] = post("/v1/sweeps", sweep.dump());
  ASSERT_EQ(submitted, 201);
  const auto [status, body] = get("/v1/sweeps/" + std::to_string(created.at("id").get<int>()) + "/continuum");
  ASSERT_EQ(status, 200);
  EXPECT_FALSE(body.at("fit").at("ok").get<bool>());
  EXPECT_NE(body.at("fit").at("reason").get<std::string>().find("at least 3"), std::string::npos);
  EXPECT_TRUE(body.at("fit").at("mu_s").is_null());
}

// Issue 32, finding 11: strtod took hex (plate_bins=0x10, min_I=0x1p-3) and only the first of
// repeated keys was looked at; the continuum route now parses with query_number, as /collapse
// and /pressure do.
TEST_F(ContinuumApi, QueryNumbersAreDecimalAndGivenOnce) {
  const json sweep = {{"name", "query"}, {"phi0", {0.85}}, {"H", {40}}, {"f", {1e-4}}, {"defaults", {{"L", 20}}}};
  const auto [submitted, created] = post("/v1/sweeps", sweep.dump());
  ASSERT_EQ(submitted, 201);
  const std::string path = "/v1/sweeps/" + std::to_string(created.at("id").get<int>()) + "/continuum";
  for (const auto& [query, field] :
       std::vector<std::pair<std::string, std::string>>{{"?plate_bins=0x10", "plate_bins"},
                                                        {"?min_I=0x1p-3", "min_I"},
                                                        {"?min_I=inf", "min_I"},
                                                        {"?min_I=%200.1", "min_I"},
                                                        {"?min_I=0.1&min_I=0.2", "min_I"},
                                                        {"?plate_bins=4&plate_bins=8", "plate_bins"},
                                                        {"?min_I=-1", "min_I"},
                                                        {"?plate_bins=1001", "plate_bins"}}) {
    const auto [status, body] = get(path + query);
    EXPECT_EQ(status, 400) << query << " " << body.dump();
    EXPECT_EQ(body.value("field", json()), field) << query;
    EXPECT_NE(body.value("error", std::string()).find("decimal number in ["), std::string::npos)
        << query << body.dump();
  }
  const auto [fraction, fraction_body] = get(path + "?plate_bins=2.5");
  EXPECT_EQ(fraction, 400);
  EXPECT_EQ(fraction_body.value("field", json()), "plate_bins");
  EXPECT_EQ(get(path + "?plate_bins=4&min_I=1e-3").first, 200);
  EXPECT_EQ(get(path + "?plate_bins=0&min_I=0").first, 200);
}
