// Unit tests of the SVG plots: well-formed XML (checked by python3's xml.etree), one series and
// one legend entry per (phi0, H), log axes that drop what they cannot draw.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "plots.hpp"
#include "svg_plot.hpp"

namespace jamflow::client {
namespace {

// Runs check_svg.py on the SVG text and returns its one-line summary.
std::string check(const std::string& svg) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("jamflow_svg_test_" + std::to_string(::getpid()) + "_" +
                     ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".svg");
  std::ofstream(path) << svg;
  const std::string command = std::string(JAMFLOW_PYTHON3) + " " + JAMFLOW_CHECK_SVG + " " + path.string();
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(command.c_str(), "r"), ::pclose);
  std::string output;
  std::array<char, 512> buffer{};
  while (pipe && std::fgets(buffer.data(), buffer.size(), pipe.get()) != nullptr) output += buffer.data();
  std::filesystem::remove(path);
  while (!output.empty() && output.back() == '\n') output.pop_back();
  return output;
}

nlohmann::json flux_answer() {
  return nlohmann::json::parse(R"({
    "sweep_id": 3,
    "series": [
      {"phi0": 0.85, "H": 10, "Q_threshold": 0.01, "points": [
        {"f": 1e-4, "Q": 0.0, "Q_err": 1e-5, "status": "jammed", "seed": 1, "job_id": 4},
        {"f": 1e-3, "Q": 0.5, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 5},
        {"f": 1e-2, "Q": 5.0, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 7}]},
      {"phi0": 0.86, "H": 20, "Q_threshold": 0.04, "points": [
        {"f": 1e-3, "Q": 0.2, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 6}]},
      {"phi0": 0.86, "H": 10, "Q_threshold": 0.01, "points": [
        {"f": 1e-3, "Q": 0.1, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 8}]}
    ]})");
}

TEST(Svg, FluxPlotHasOneSeriesPerPairAndDropsZeroFluxOnTheLogAxis) {
  const Plot plot = flux_plot(flux_answer());
  EXPECT_TRUE(plot.x_log);
  EXPECT_TRUE(plot.y_log);
  const std::string svg = render_svg(plot);
  EXPECT_NE(svg.find("1 point(s) not drawable"), std::string::npos);
  EXPECT_EQ(check(svg),
            "series=3 legend=3 points=4 axes=f  [k d0/m0]|Q  [sqrt(m0 k)] labels=(0.85, 10)|(0.86, 20)|(0.86, 10)");
}

TEST(Svg, LabelsAreEscaped) {
  Plot plot{"a < b & \"c\"", "x <", "y >", false, false, {Series{"(0.85, 20) & <more>", {{1, 2}, {2, 3}}}}};
  const std::string svg = render_svg(plot);
  EXPECT_EQ(svg.find("a < b"), std::string::npos);
  EXPECT_EQ(check(svg), "series=1 legend=1 points=2 axes=x <|y > labels=(0.85, 20) & <more>");
}

TEST(Svg, EmptyPlotIsStillAValidDocument) {
  const std::string svg = render_svg(Plot{"nothing", "x", "y", true, true, {}});
  EXPECT_NE(svg.find("no data to plot"), std::string::npos);
  EXPECT_EQ(check(svg), "series=0 legend=0 points=0 axes=x|y labels=");
}

TEST(Svg, PressurePlotAddsTheFitLine) {
  const auto pressure = nlohmann::json::parse(R"({
    "sweep_id": 1, "P_threshold": 1e-5,
    "series": [{"H": 10, "points": [{"phi0": 0.85, "P": 0.003, "P_err": 0, "seed": 1, "job_id": 1},
                                    {"phi0": 0.87, "P": 0.011, "P_err": 0, "seed": 1, "job_id": 2}],
                "fit": {"ok": true, "B": 0.4, "phi_c": 0.8425}, "threshold": {"state": "bracketed", "phi_c": 0.85}}],
    "combined": {"fit": {"ok": true, "B": 0.4, "phi_c": 0.8425}, "threshold": {"state": "all_above", "phi_c": 0.85}}})");
  const Plot plot = pressure_plot(pressure);
  ASSERT_EQ(plot.series.size(), 2U);
  EXPECT_TRUE(plot.series[1].dashed);
  EXPECT_NEAR(plot.series[0].points[0].first, 0.0075, 1e-12);
  const std::string summary = check(render_svg(plot));
  EXPECT_EQ(summary.substr(0, summary.find(" axes=")), "series=2 legend=2 points=2");
}

TEST(Svg, CollapsePlotsReadBothTables) {
  const auto collapse = nlohmann::json::parse(R"({
    "sweep_id": 1, "phi_c": 0.843, "phi_c_source": "query", "B": 0.4,
    "fc_scaling": {"equation": "Eq:scaling_fc", "F_slope": 0.02,
      "rows": [{"phi0": 0.85, "H": 10, "phi0_minus_phi_c": 0.007, "fc_H": 0.0002, "mu_s": 0.1},
               {"phi0": 0.86, "H": 20, "phi0_minus_phi_c": 0.017, "fc_H": 0.0004, "mu_s": 0.1}]},
    "flux_scaling": {"equation": "Eq:scaling",
      "rows": [{"phi0": 0.85, "H": 10, "f": 1e-3, "Q": 0.1, "x": 1.4, "y": 0.01},
               {"phi0": 0.85, "H": 10, "f": 2e-3, "Q": 0.3, "x": 2.8, "y": 0.04},
               {"phi0": 0.86, "H": 20, "f": 1e-3, "Q": 0.3, "x": 1.2, "y": 0.006}],
      "onset_fit": {"ok": true, "alpha": 0.01, "beta": 1.0}}})");
  const Plot flux = flux_collapse_plot(collapse);
  ASSERT_EQ(flux.series.size(), 3U);  // two (phi0, H) and the master curve
  EXPECT_TRUE(flux.series[2].dashed);
  const Plot fc = fc_collapse_plot(collapse);
  ASSERT_EQ(fc.series.size(), 3U);  // H = 10, H = 20 and the slope
  EXPECT_EQ(fc.series[0].label, "H = 10");
  const std::string summary = check(render_svg(flux));
  EXPECT_EQ(summary.substr(0, summary.find(" axes=")), "series=3 legend=3 points=3");
}

TEST(Svg, LogTicksAreDecades) {
  const auto ticks = axis_ticks(1e-6, 1e-2, true);
  ASSERT_EQ(ticks.size(), 5U);
  EXPECT_NEAR(ticks.front(), 1e-6, 1e-18);
  EXPECT_NEAR(ticks.back(), 1e-2, 1e-14);
  const auto lin = axis_ticks(0.0, 1.0, false);
  EXPECT_GE(lin.size(), 5U);
  EXPECT_EQ(lin.front(), 0.0);
}

}  // namespace
}  // namespace jamflow::client
