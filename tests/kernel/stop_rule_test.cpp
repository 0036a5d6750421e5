// The stop rules as the protocol sees them: found by name in the table, each keeps the canonical
// "stop" object stored jobs have (their identity), reads back what it prints, and answers the
// protocol's questions (what it samples, when it says stop) as its rule says.
#include <cmath>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "jamflow/scene.hpp"
#include "jamflow/stop_rule.hpp"

namespace jamflow {
namespace {

std::shared_ptr<const StopRule> rule_of(const std::string& stop_text) {
  return parse_stop_rule(nlohmann::json::parse(stop_text));
}

std::string refusal(const std::string& stop_text) {
  try {
    rule_of(stop_text);
  } catch (const SceneError& error) {
    return error.field() + ": " + error.what();
  }
  return "accepted";
}

// The canonical texts of the stop objects as the enum-and-if-chain code wrote them (before the
// rules were objects): a stored job's identity depends on these bytes.
TEST(StopRule, EveryRuleKeepsTheCanonicalTextOfStoredJobs) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"rule": "steady"})", R"({"balance_tol":0.01,"rel_tol":0.02,"rule":"steady"})"},
      {R"({"rule": "steady", "rel_tol": 0.05, "balance_tol": 0.02})",
       R"({"balance_tol":0.02,"rel_tol":0.05,"rule":"steady"})"},
      {R"({"rule": "classify"})", R"({"balance_tol":0.01,"rel_tol":0.02,"rule":"classify"})"},
      {R"({"rule": "classify", "stop_on": "either"})", R"({"balance_tol":0.01,"rel_tol":0.02,"rule":"classify"})"},
      {R"({"rule": "classify", "stop_on": "below", "rel_tol": 0.03})",
       R"({"balance_tol":0.01,"rel_tol":0.03,"rule":"classify","stop_on":"below"})"},
      {R"({"rule": "fixed", "time": 150})", R"({"rule":"fixed","time":150.0})"},
      {R"({"rule": "static"})", R"({"rule":"static"})"},
      {R"({"rule": "static", "prepare": false})", R"({"rule":"static"})"},
      {R"({"rule": "static", "prepare": true})", R"({"prepare":true,"rule":"static"})"},
      {R"({"rule": "static", "max_iterations": 1000000})", R"({"max_iterations":1000000,"rule":"static"})"},
  };
  for (const auto& [text, canonical] : cases) {
    const auto rule = rule_of(text);
    EXPECT_EQ(rule->canonical_json().dump(), canonical) << text;
    EXPECT_EQ(parse_stop_rule(rule->canonical_json())->canonical_json(), rule->canonical_json()) << text;
  }
  // Scene{} and a scene without "stop" have the default rule, steady at its default tolerances.
  EXPECT_EQ(canonical_json(Scene{}).at("stop").dump(), R"({"balance_tol":0.01,"rel_tol":0.02,"rule":"steady"})");
}

TEST(StopRule, TheTableFindsEachRuleByItsName) {
  std::set<std::string> names;
  for (const StopRuleEntry& entry : stop_rule_table()) {
    EXPECT_TRUE(names.insert(entry.name).second) << entry.name << " is in the table twice";
    nlohmann::json doc = {{"rule", entry.name}};
    if (std::string(entry.name) == "fixed") doc["time"] = 10.0;
    EXPECT_STREQ(parse_stop_rule(doc)->name(), entry.name);
  }
  EXPECT_EQ(names, (std::set<std::string>{"steady", "fixed", "classify", "static"}));
  EXPECT_EQ(refusal(R"({"rule": "soon"})"),
            R"(stop.rule: stop.rule must be "classify", "fixed", "static" or "steady", got "soon")");
  EXPECT_EQ(refusal(R"({"time": 5})"),
            R"(stop.rule: stop.rule is required: "classify", "fixed", "static" or "steady")");
  EXPECT_EQ(refusal(R"({"rule": 3})").substr(0, 11), "stop.rule: ");
  EXPECT_EQ(refusal(R"([1])").substr(0, 6), "stop: ");
  // Each rule refuses the others' parameters, with the field named.
  EXPECT_EQ(refusal(R"({"rule": "fixed", "time": 5, "rel_tol": 0.1})").substr(0, 14), "stop.rel_tol: ");
  EXPECT_EQ(refusal(R"({"rule": "steady", "prepare": true})").substr(0, 14), "stop.prepare: ");
  EXPECT_EQ(refusal(R"({"rule": "steady", "stop_on": "below"})").substr(0, 14), "stop.stop_on: ");
  EXPECT_EQ(refusal(R"({"rule": "steady", "rel_tol": 0.9})"),
            "stop.rel_tol: stop.rel_tol must be in [0.0001, 0.5], got 0.9");
}

// What each rule samples and when it says stop.
TEST(StopRule, EachRuleAnswersTheProtocolsQuestions) {
  const auto steady = rule_of(R"({"rule": "steady", "rel_tol": 0.05})");
  ASSERT_NE(steady->window_tolerances(), nullptr);
  EXPECT_EQ(steady->window_tolerances()->rel_tol, 0.05);
  EXPECT_EQ(steady->window_tolerances()->balance_tol, 0.01);
  EXPECT_FALSE(steady->stops_on_side(ThresholdSide::above));  // the classifier's side is only recorded
  EXPECT_FALSE(steady->stops_on_side(ThresholdSide::below));
  EXPECT_TRUE(std::isinf(steady->production_time_limit()));
  EXPECT_TRUE(steady->has_production());

  const auto classify = rule_of(R"({"rule": "classify"})");
  EXPECT_NE(classify->window_tolerances(), nullptr);
  EXPECT_TRUE(classify->stops_on_side(ThresholdSide::above));
  EXPECT_TRUE(classify->stops_on_side(ThresholdSide::below));
  const auto below_only = rule_of(R"({"rule": "classify", "stop_on": "below"})");
  EXPECT_FALSE(below_only->stops_on_side(ThresholdSide::above));
  EXPECT_TRUE(below_only->stops_on_side(ThresholdSide::below));

  const auto fixed = rule_of(R"({"rule": "fixed", "time": 150})");
  EXPECT_EQ(fixed->window_tolerances(), nullptr);  // never steady, never unsettled
  EXPECT_EQ(fixed->production_time_limit(), 150.0);
  EXPECT_TRUE(fixed->has_production());

  const auto relaxed = rule_of(R"({"rule": "static"})");
  EXPECT_FALSE(relaxed->has_production());
  EXPECT_FALSE(relaxed->relaxes_after_preparation());
  EXPECT_EQ(relaxed->relaxation_cap(), k_default_fire_max_iterations);
  const auto prepared = rule_of(R"({"rule": "static", "prepare": true, "max_iterations": 5000})");
  EXPECT_TRUE(prepared->relaxes_after_preparation());
  EXPECT_EQ(prepared->relaxation_cap(), 5000);
  // Rules with production keep the default cap for every relaxation.
  EXPECT_EQ(steady->relaxation_cap(), k_default_fire_max_iterations);
}

}  // namespace
}  // namespace jamflow
