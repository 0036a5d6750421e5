// Scene validation: every refusal names its field and the allowed range.
#include "jamflow/hash.hpp"
#include "jamflow/memory_estimate.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"

#include <gtest/gtest.h>

namespace jamflow {
namespace {

std::string refused_field(const std::string& text) {
  try {
    parse_scene_text(text);
  } catch (const SceneError& error) {
    return error.field() + ": " + error.what();
  }
  return "accepted";
}

TEST(Scene, FillsDefaultsAndCountsDisks) {
  const Scene scene = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})");
  EXPECT_EQ(scene.L, 200);
  EXPECT_DOUBLE_EQ(scene.size_ratio, 1.4);
  EXPECT_DOUBLE_EQ(scene.dt, 0.05);
  EXPECT_DOUBLE_EQ(scene.prep_force, 0.05 / 20);
  // phi0 = pi N (1 + s^2) / (8 L H)  =>  N = 8 * 200 * 20 * 0.85 / (pi * 2.96) = 2925.02, to even 2926.
  EXPECT_EQ(particle_count(scene), 2926);
  EXPECT_NEAR(realised_phi0(scene, 2926), 0.85, 1e-3);
}

TEST(Scene, RefusesWithTheFieldNamed) {
  EXPECT_EQ(refused_field(R"({"phi0": 1.2, "H": 20, "f": 0})"), "phi0: phi0 must be in (0, 0.95], got 1.2");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 4, "f": 0})").substr(0, 3), "H: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": -1})").substr(0, 3), "f: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20})").substr(0, 3), "f: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "colour": 1})").substr(0, 8), "colour: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "L": 2})").substr(0, 3), "L: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "L": 20.5})").substr(0, 3), "L: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "dt": 0})").substr(0, 4), "dt: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "dt": 0.5})").substr(0, 4), "dt: ");
  EXPECT_EQ(refused_field(R"({"phi0": "0.85", "H": 20, "f": 0})").substr(0, 6), "phi0: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "soon"}})").substr(0, 11), "stop.rule: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "steady", "rel_tol": 0}})").substr(0, 14),
            "stop.rel_tol: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "fixed"}})").substr(0, 11),
            "stop.time: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "threads": 0})").substr(0, 9), "threads: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "profile_every": 3})"),
            "profile_every: profile_every must be 1, 2, 4, 8 or 16 (samples between two profile samples), got 3");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "profile_every": 32})").substr(0, 15), "profile_every: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "seed": -3})").substr(0, 6), "seed: ");
  EXPECT_EQ(refused_field(R"([1, 2])").substr(0, 2), ": ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85,)").substr(0, 2), ": ");
}

TEST(Scene, IdentityIgnoresKeyOrderAndThreadsButNotPhysics) {
  const Scene a = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "threads": 2})");
  const Scene b = parse_scene_text(R"({"f": 0.0001, "H": 20.0, "phi0": 0.85, "L": 200})");
  const Scene c = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 2e-4})");
  EXPECT_EQ(scene_hash(a), scene_hash(b));
  EXPECT_NE(scene_hash(a), scene_hash(c));
  EXPECT_EQ(scene_hash(a).size(), 32u);
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(a))), canonical_text(a));
}

// profile_every changes what a result reports, not the preparation: another scene of the same
// family; the default stays out of the canonical form.
TEST(Scene, TheProfileCadenceIsPartOfTheSceneButNotOfTheFamily) {
  const Scene by_default = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})");
  const Scene as_default = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "profile_every": 4})");
  const Scene every = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "profile_every": 1})");
  EXPECT_EQ(by_default.profile_every, k_default_profile_every);
  EXPECT_EQ(canonical_text(as_default), canonical_text(by_default));
  EXPECT_EQ(canonical_json(by_default).count("profile_every"), 0u);
  EXPECT_EQ(canonical_json(every).at("profile_every"), 1);
  EXPECT_NE(scene_hash(every), scene_hash(by_default));
  EXPECT_EQ(family_hash(every), family_hash(by_default));
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(every))), canonical_text(every));
}

TEST(Scene, IdentityIncludesThePhysicsVersion) {
  const Scene scene = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})");
  EXPECT_EQ(scene.physics_version, k_physics_version);
  EXPECT_EQ(canonical_json(scene).at("physics_version"), k_physics_version);
  Scene older = scene;
  older.physics_version = k_physics_version - 1;  // how an older build's canonical text reads
  EXPECT_NE(scene_hash(older), scene_hash(scene));
  EXPECT_NE(family_hash(older), family_hash(scene));
  // A canonical text names its version and reads back; another version is refused by name.
  EXPECT_EQ(canonical_text(parse_scene_text(canonical_text(scene))), canonical_text(scene));
  const std::string next =
      R"({"phi0": 0.85, "H": 20, "f": 1e-4, "physics_version": )" + std::to_string(k_physics_version + 1) + "}";
  EXPECT_EQ(refused_field(next).substr(0, 17), "physics_version: ");
  EXPECT_THROW(Simulation{older}, SceneError);
}

TEST(Scene, MinusZeroIsZero) {
  const Scene minus = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": -0.0, "prep_time": -0.0})");
  const Scene plus = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "prep_time": 0})");
  EXPECT_EQ(canonical_text(minus), canonical_text(plus));
  EXPECT_EQ(scene_hash(minus), scene_hash(plus));
  Scene built = plus;
  built.f = -0.0;  // a scene made in code rather than parsed
  EXPECT_EQ(canonical_text(built), canonical_text(plus));
}

// The identity hash is XXH3-128 (xxHash's own test vector for the empty input).
TEST(Scene, HashIsXxh3With128Bits) {
  EXPECT_EQ(hash128_hex(""), "99aa06d3014798d86001c324468d497f");
  EXPECT_EQ(scene_hash(parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})")),
            hash128_hex(canonical_text(parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})"))));
}

TEST(Scene, TheClassifyRuleIsItsOwnComputationInTheSameFamily) {
  const Scene steady = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4})");
  const Scene classify = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "classify"}})");
  EXPECT_STREQ(classify.stop->name(), "classify");
  ASSERT_NE(classify.stop->window_tolerances(), nullptr);
  EXPECT_EQ(classify.stop->window_tolerances()->rel_tol, 0.02);  // the steady rule's, its fallback
  EXPECT_NE(scene_hash(steady), scene_hash(classify));
  EXPECT_EQ(family_hash(steady), family_hash(classify));  // shares the prepared state
  EXPECT_EQ(canonical_json(classify).at("stop").at("rule"), "classify");
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(classify))), canonical_text(classify));
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "classify", "time": 5}})").substr(0, 10),
            "stop.time:");
  // stop_on: "either" is the default and leaves the identity as it was; "below" is another
  // computation of the same family; anything else is refused with the field named.
  const Scene either =
      parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "classify", "stop_on": "either"}})");
  const Scene only_below =
      parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "classify", "stop_on": "below"}})");
  EXPECT_EQ(scene_hash(either), scene_hash(classify));
  EXPECT_FALSE(canonical_json(classify).at("stop").contains("stop_on"));
  EXPECT_NE(scene_hash(only_below), scene_hash(classify));
  EXPECT_EQ(family_hash(only_below), family_hash(classify));
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(only_below))), canonical_text(only_below));
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "classify", "stop_on": "above"}})")
                .substr(0, 13),
            "stop.stop_on:");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "steady", "stop_on": "below"}})")
                .substr(0, 13),
            "stop.stop_on:");
}

// stop.rule "static": a relaxation at f = 0, another computation of the f = 0 family; prepare is
// written only when set; f > 0 and unknown or mistyped keys are refused with the field named.
TEST(Scene, TheStaticRuleIsARelaxationAtZeroForce) {
  const Scene dynamic = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0})");
  const Scene relaxed = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "static"}})");
  const Scene prepared =
      parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "static", "prepare": true}})");
  EXPECT_STREQ(relaxed.stop->name(), "static");
  EXPECT_FALSE(relaxed.stop->has_production());
  EXPECT_FALSE(relaxed.stop->relaxes_after_preparation());
  EXPECT_TRUE(prepared.stop->relaxes_after_preparation());
  EXPECT_EQ(canonical_json(relaxed).at("stop"), nlohmann::json({{"rule", "static"}}));
  EXPECT_EQ(canonical_json(prepared).at("stop").at("prepare"), true);
  EXPECT_EQ(
      scene_hash(parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "static", "prepare": false}})")),
      scene_hash(relaxed));
  EXPECT_NE(scene_hash(relaxed), scene_hash(dynamic));
  EXPECT_NE(scene_hash(relaxed), scene_hash(prepared));
  EXPECT_EQ(family_hash(relaxed), family_hash(dynamic));
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(prepared))), canonical_text(prepared));
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(relaxed))), canonical_text(relaxed));
  const std::string forced = refused_field(R"({"phi0": 0.85, "H": 20, "f": 1e-4, "stop": {"rule": "static"}})");
  EXPECT_EQ(forced.substr(0, 11), "stop.rule: ") << forced;
  EXPECT_NE(forced.find("needs f = 0"), std::string::npos) << forced;
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "static", "prepare": 1}})").substr(0, 14),
            "stop.prepare: ");
  EXPECT_EQ(
      refused_field(R"({"phi0": 0.85, "H": 20, "f": 0, "stop": {"rule": "static", "rel_tol": 0.1}})").substr(0, 14),
      "stop.rel_tol: ");
}

// stop.max_iterations (static only): FIRE's cap on the relaxation that ends the run. Left out,
// or given as the default, the canonical text (and so the job identity) is the one stored
// scenes have always had; another value is another computation of the same family.
TEST(Scene, TheStaticRulesIterationCapKeepsTheIdentityOfScenesWithoutIt) {
  const Scene relaxed = parse_scene_text(R"({"phi0": 0.85, "H": 12, "L": 20, "f": 0, "stop": {"rule": "static"}})");
  // The canonical text a static scene had before the field existed (a stored job's).
  EXPECT_EQ(
      canonical_text(relaxed),
      R"({"H":12.0,"L":20,"dt":0.05,"eta":1.0,"f":0.0,"max_time":100000.0,"phi0":0.85,"physics_version":3,)"
      R"("prep_force":0.004166666666666667,"prep_time":120.0,"seed":1,"size_ratio":1.4,"stop":{"rule":"static"}})");
  EXPECT_EQ(relaxed.stop->relaxation_cap(), k_default_fire_max_iterations);
  const Scene as_default = parse_scene_text(
      R"({"phi0": 0.85, "H": 12, "L": 20, "f": 0, "stop": {"rule": "static", "max_iterations": 200000}})");
  EXPECT_EQ(canonical_text(as_default), canonical_text(relaxed));
  const Scene longer = parse_scene_text(
      R"({"phi0": 0.85, "H": 12, "L": 20, "f": 0, "stop": {"rule": "static", "max_iterations": 2e6}})");
  EXPECT_EQ(longer.stop->relaxation_cap(), 2'000'000);
  EXPECT_EQ(canonical_json(longer).at("stop").at("max_iterations"), 2'000'000);
  EXPECT_NE(scene_hash(longer), scene_hash(relaxed));
  EXPECT_EQ(family_hash(longer), family_hash(relaxed));
  EXPECT_EQ(canonical_text(parse_scene(canonical_json(longer))), canonical_text(longer));
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 12, "f": 0, "stop": {"rule": "static", "max_iterations": 99}})"),
            "stop.max_iterations: stop.max_iterations must be an integer in [100, 1000000000], got 99");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 12, "f": 0, "stop": {"rule": "static", "max_iterations": 1500.5}})")
                .substr(0, 21),
            "stop.max_iterations: ");
  EXPECT_EQ(refused_field(R"({"phi0": 0.85, "H": 12, "f": 1e-4, "stop": {"rule": "steady", "max_iterations": 1000}})")
                .substr(0, 21),
            "stop.max_iterations: ");
}

// The scene that once aborted a worker with std::bad_alloc (43,014 disks, a 3 GB cell grid) is
// refused by validation with the field named; the paper's channels are far inside the limit.
TEST(Scene, MemoryBeyondTheLimitIsRefusedWithTheFieldNamed) {
  const std::string giant = R"({"phi0": 1e-4, "H": 5000, "L": 100000, "f": 1e-3})";
  const std::string refusal = refused_field(giant);
  EXPECT_EQ(refusal.substr(0, 3), "L: ") << refusal;
  EXPECT_NE(refusal.find("memory"), std::string::npos) << refusal;
  const Scene paper = parse_scene_text(R"({"phi0": 0.85, "H": 400, "L": 200, "f": 1e-3})");
  EXPECT_LT(estimate_memory(paper).total(), k_scene_memory_limit / 20);
  // Dense and large but within the limit: 1.5 million disks.
  const Scene large = parse_scene_text(R"({"phi0": 0.85, "H": 400, "L": 5000, "f": 1e-3})");
  EXPECT_LT(estimate_memory(large).total(), k_scene_memory_limit);
  EXPECT_GT(estimate_memory(large).disks, estimate_memory(large).cell_grid);
}

}  // namespace
}  // namespace jamflow
