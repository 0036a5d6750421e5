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

TEST(SweepRequest, StoredSearchReadsItsOptionsBack) {
  const json request = {{"phi0", {0.85}},
                        {"H", {50}},
                        {"seeds", json::parse("[5, 6, 7]")},  // as parsed from a request: unsigned
                        {"fc_search", {{"ci", 0.2}, {"max_jobs", 20}, {"classify", false}}}};
  const auto stored = js::stored_fc_search(request);
  ASSERT_TRUE(stored);
  EXPECT_FALSE(stored->bisection_record);
  EXPECT_DOUBLE_EQ(stored->design.ci, 0.2);
  EXPECT_EQ(stored->design.max_jobs, 20);
  EXPECT_FALSE(stored->classify);
  EXPECT_EQ(stored->seed_pool, (std::vector<std::uint64_t>{5, 6, 7}));
  EXPECT_FALSE(js::stored_fc_search({{"phi0", {0.85}}}));
}

// A store of before 2026-12-25: a bisection search (method or any of its keys, one seed) reads
// as its record, and an f50 search's f_min and f_max, removed since, are left out, so that both
// still answer /fc; a new request with any of them is refused by name.
TEST(SweepRequest, StoredSearchesOfRemovedOptionsStillRead) {
  for (const json& options : {json{{"method", "bisection"}}, json{{"rel_tol", 0.05}, {"replicas", 3}},
                              json{{"prep_force_factor", 4.0}, {"mu_s", 0.09}}}) {
    const auto stored = js::stored_fc_search({{"fc_search", options}, {"seeds", json::parse("[4]")}});
    ASSERT_TRUE(stored) << options.dump();
    EXPECT_TRUE(stored->bisection_record) << options.dump();
    EXPECT_EQ(stored->seed_pool, std::vector<std::uint64_t>{4}) << options.dump();
    EXPECT_NE(refused_field({{"phi0", {0.85}}, {"H", {50}}, {"fc_search", options}}), "(accepted)");
  }
  EXPECT_DOUBLE_EQ(js::stored_fc_search({{"fc_search", {{"mu_s", 0.09}, {"replicas", 3}}}})->mu_s, 0.09);
  EXPECT_EQ(js::stored_fc_search({{"fc_search", {{"method", "bisection"}}}})->seed_pool,
            std::vector<std::uint64_t>{1});  // the bisection's default seed
  const auto f50 = js::stored_fc_search({{"fc_search", {{"ci", 0.2}, {"f_min", 1e-6}, {"f_max", 1e-3}}}});
  ASSERT_TRUE(f50);
  EXPECT_FALSE(f50->bisection_record);
  EXPECT_DOUBLE_EQ(f50->design.ci, 0.2);
  EXPECT_EQ(refused_field({{"phi0", {0.85}}, {"H", {50}}, {"fc_search", {{"f_min", 1e-6}}}}), "fc_search.f_min");
  EXPECT_EQ(refused_field({{"phi0", {0.85}}, {"H", {50}}, {"fc_search", {{"rel_tol", 0.05}}}}), "fc_search.rel_tol");
}

TEST(SweepRequest, MakeSceneIsTheKernelsCanonicalScene) {
  const std::string text = js::make_scene(json::object(), 0.85, 50.0, 1e-4, 3);
  const jamflow::Scene scene = jamflow::parse_scene_text(text);
  EXPECT_EQ(text, jamflow::canonical_text(scene));
  EXPECT_DOUBLE_EQ(scene.phi0, 0.85);
  EXPECT_EQ(scene.seed, 3u);
}

}  // namespace
