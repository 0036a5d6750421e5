// The dashboard routes of jamflow-server: the page and its files with a self-only
// Content-Security-Policy and exact content types, 404/405 for anything else, and the API
// untouched. Works whether or not the dashboard was embedded (then / says how to build it).
#include <httplib.h>

#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "dashboard_assets.hpp"
#include "in_process_server.hpp"
#include "jamflow/http/server.hpp"

namespace {

class DashboardRoutes : public ::testing::Test {
 protected:
  void SetUp() override {
    m_instance = std::make_unique<jamflow::test::InProcessServer>(
        "jamflow_dashboard_test", [](jamflow::http::ServerOptions& options) { options.token = "secret"; });
    m_port = m_instance->port();
  }
  void TearDown() override { m_instance.reset(); }
  httplib::Client client() const { return httplib::Client("127.0.0.1", m_port); }

  std::unique_ptr<jamflow::test::InProcessServer> m_instance;
  int m_port = 0;
};

void expect_strict_headers(const httplib::Result& res) {
  const std::string csp = res->get_header_value("Content-Security-Policy");
  EXPECT_NE(csp.find("default-src 'none'"), std::string::npos) << csp;
  EXPECT_NE(csp.find("script-src 'self'"), std::string::npos) << csp;
  EXPECT_EQ(csp.find("unsafe-inline"), std::string::npos) << csp;
  EXPECT_EQ(csp.find("unsafe-eval"), std::string::npos) << csp;
  EXPECT_EQ(res->get_header_value("X-Content-Type-Options"), "nosniff");
  EXPECT_EQ(res->get_header_value("X-Frame-Options"), "DENY");
}

TEST_F(DashboardRoutes, PageIsServedWithoutTokenAndWithStrictHeaders) {
  auto c = client();
  const auto res = c.Get("/", {{"Accept-Encoding", "gzip, br"}});
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(res->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(res->get_header_value("Content-Encoding"), "");  // sent as embedded, not recompressed
  expect_strict_headers(res);
  if (jamflow::http::dashboard_assets().empty()) {
    EXPECT_NE(res->body.find("npm ci"), std::string::npos) << res->body;
    EXPECT_NE(res->body.find(std::string(jamflow::http::dashboard_build_note())), std::string::npos);
  } else {
    EXPECT_NE(res->body.find(R"(<script type="module" src="/dashboard/app.js"></script>)"), std::string::npos);
  }
}

TEST_F(DashboardRoutes, EveryEmbeddedFileHasItsTypeAndBytes) {
  auto c = client();
  for (const auto& asset : jamflow::http::dashboard_assets()) {
    const auto res = c.Get("/dashboard/" + std::string(asset.name));
    ASSERT_TRUE(res) << asset.name;
    EXPECT_EQ(res->status, 200) << asset.name;
    EXPECT_EQ(res->get_header_value("Content-Type"), asset.content_type);
    EXPECT_EQ(res->body, asset.bytes) << asset.name;
    expect_strict_headers(res);
  }
  const auto names = jamflow::http::dashboard_assets();
  if (!names.empty()) {
    bool script = false;
    for (const auto& a : names)
      script = script || (a.name == "app.js" && a.content_type == "text/javascript; charset=utf-8");
    EXPECT_TRUE(script);
  }
}

TEST_F(DashboardRoutes, UnknownFilesAre404AndWritesAre405) {
  auto c = client();
  const auto missing = c.Get("/dashboard/nothing.js");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(nlohmann::json::parse(missing->body).at("error"), "no such dashboard file: nothing.js");
  const auto nested = c.Get("/dashboard/../healthz");
  ASSERT_TRUE(nested);
  EXPECT_NE(nested->status, 200);
  const auto post = c.Post("/", "{}", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);
  EXPECT_EQ(post->get_header_value("Allow"), "GET");
  // The API beside it is unchanged.
  const auto sweeps = c.Get("/v1/sweeps");
  ASSERT_TRUE(sweeps);
  EXPECT_EQ(sweeps->status, 200);
}

}  // namespace
