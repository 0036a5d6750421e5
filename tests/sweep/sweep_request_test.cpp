// server/sweep's request model without HTTP: what a refused request names, what a stored one
// reads back as.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/sweep/invalid_request.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace {

using nlohmann::json;
namespace js = jamflow::sweep;

// The field an InvalidRequest names, or "(none)" / "(accepted)".
std::string refused_field(const json& request) {
  try {
    (void)js::parse_sweep_request(request, 100000);
  } catch (const js::InvalidRequest& e) {
    return e.field().value_or("(none)");
  }
  return "(accepted)";
}

TEST(SweepRequest, RefusalNamesTheFieldAndItsRange) {
  const json search = {{"phi0", {0.85}}, {"H", {50}}, {"fc_search", {{"ci", 0.001}}}};
  EXPECT_EQ(refused_field(search), "fc_search.ci");
  try {
    (void)js::parse_sweep_request(search, 100000);
  } catch (const js::InvalidRequest& e) {
    EXPECT_NE(std::string(e.what()).find("0.01"), std::string::npos) << e.what();  // the allowed range
  }
  EXPECT_EQ(refused_field({{"phi0", {0.85}}, {"H", {50}}, {"f", {1e-4}}, {"bogus", 1}}), "bogus");
  EXPECT_EQ(refused_field({{"phi0", {0.85}}, {"H", {50}}, {"f", {1e-4}}}), "(accepted)");
}

TEST(SweepRequest, StoredSearchReadsItsOptionsAndMaxTimeBack) {
  const json request = {{"phi0", {0.85}},
                        {"H", {50}},
                        {"fc_search", {{"ci", 0.2}, {"max_jobs", 20}}},
                        {"defaults", {{"max_time", 4000}}}};
  const auto stored = js::stored_fc_search(request);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->method, js::FcSearchRequest::Method::f50);
  EXPECT_DOUBLE_EQ(stored->design.ci, 0.2);
  EXPECT_EQ(stored->design.max_jobs, 20);
  EXPECT_DOUBLE_EQ(stored->max_time, 4000.0);
  // Without defaults.max_time the kernel's scene default is the cap.
  EXPECT_DOUBLE_EQ(js::stored_fc_search({{"fc_search", json::object()}})->max_time, jamflow::Scene{}.max_time);
  EXPECT_FALSE(js::stored_fc_search({{"phi0", {0.85}}}));
}

TEST(SweepRequest, MakeSceneIsTheKernelsCanonicalScene) {
  const std::string text = js::make_scene(json::object(), 0.85, 50.0, 1e-4, 3);
  const jamflow::Scene scene = jamflow::parse_scene_text(text);
  EXPECT_EQ(text, jamflow::canonical_text(scene));
  EXPECT_DOUBLE_EQ(scene.phi0, 0.85);
  EXPECT_EQ(scene.seed, 3u);
}

}  // namespace
