// Unit tests of the CLI's aligned tables, CSV and sweep-request flags.
#include <gtest/gtest.h>

#include "api_client.hpp"
#include "report.hpp"
#include "sweep_request.hpp"
#include "table.hpp"

namespace jamflow::client {
namespace {

TEST(Table, AlignedRightAlignsNumbersAndLeftAlignsText) {
  Table table{"", {"phi0", "status", "Q"}, {{"0.85", "flowing", "1.5"}, {"0.9", "jammed", ""}}};
  EXPECT_EQ(render_aligned(table), "phi0  status     Q\n"
                                   "----  -------  ---\n"
                                   "0.85  flowing  1.5\n"
                                   " 0.9  jammed     -\n");
}

TEST(Table, AlignedCountsUtf8CodePointsAsOneColumn) {
  Table table{"", {"φ0", "x"}, {{"0.85", "1"}}};
  EXPECT_EQ(render_aligned(table), "  φ0  x\n----  -\n0.85  1\n");
}

TEST(Table, TitleIsPrintedAboveTheHeader) {
  Table table{"f_c per (phi0, H)", {"a"}, {{"1"}}};
  EXPECT_EQ(render_aligned(table), "f_c per (phi0, H)\na\n-\n1\n");
}

TEST(Table, CsvQuotesOnlyWhatNeedsIt) {
  Table table{"ignored", {"name", "Q"}, {{"a,b", "1"}, {"say \"hi\"", ""}, {"plain", "2"}}};
  EXPECT_EQ(render_csv(table), "name,Q\n\"a,b\",1\n\"say \"\"hi\"\"\",\nplain,2\n");
}

TEST(Table, ShortRowsArePadded) {
  Table table{"", {"a", "b"}, {{"1"}}};
  EXPECT_EQ(render_csv(table), "a,b\n1,\n");
}

TEST(Table, NumbersKeepSixSignificantDigits) {
  EXPECT_EQ(format_number(0.000123456789), "0.000123457");
  EXPECT_EQ(format_number(1e-7), "1e-07");
  EXPECT_EQ(format_number(20.0), "20");
  EXPECT_EQ(format_optional(std::nullopt), "");
}

// A flux answer as docs/api.md describes it.
nlohmann::json flux_answer() {
  return nlohmann::json::parse(R"({
    "sweep_id": 3,
    "series": [
      {"phi0": 0.85, "H": 10, "Q_threshold": 0.01, "points": [
        {"f": 1e-4, "Q": 0.0, "Q_err": 1e-5, "status": "jammed", "seed": 1, "job_id": 4},
        {"f": 1e-3, "Q": 0.5, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 5}]},
      {"phi0": 0.86, "H": 20, "Q_threshold": 0.04, "points": [
        {"f": 1e-3, "Q": 0.2, "Q_err": 0.01, "status": "flowing", "seed": 1, "job_id": 6}]}
    ]})");
}

TEST(Report, FlattensSeriesIntoOneRowPerPoint) {
  const Report report = make_report(flux_answer(), preferred_columns());
  ASSERT_EQ(report.tables.size(), 1U);
  const Table& t = report.tables[0];
  EXPECT_EQ(t.title, "series");
  ASSERT_EQ(t.rows.size(), 3U);
  ASSERT_GE(t.columns.size(), 6U);
  EXPECT_EQ(t.columns[0], "phi0");
  EXPECT_EQ(t.columns[1], "H");
  EXPECT_EQ(t.columns[2], "f");
  EXPECT_EQ(t.columns[3], "Q");
  EXPECT_EQ(t.rows[2][0], "0.86");
  EXPECT_EQ(t.rows[2][1], "20");
  EXPECT_EQ(t.rows[2][2], "0.001");
  ASSERT_EQ(report.notes.size(), 1U);
  EXPECT_EQ(report.notes[0].first, "sweep_id");
  EXPECT_EQ(report.notes[0].second, "3");
}

TEST(Report, CsvOfTheFluxAnswerIsOneHeaderAndOneLinePerPoint) {
  const std::string csv = render_report_csv(make_report(flux_answer(), preferred_columns()));
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "phi0,H,f,Q,Q_err,status,Q_threshold,job_id,seed");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4);
  EXPECT_NE(csv.find("\n0.85,10,0.0001,0,1e-05,jammed,0.01,4,1\n"), std::string::npos);
}

TEST(Report, NestedObjectsBecomeDottedColumnsAndNotes) {
  const auto answer = nlohmann::json::parse(R"({"phi_c": 0.843, "fit": {"B": 0.4, "ok": true},
    "rows": [{"H": 10, "bracket": {"below": 1, "above": 2}}]})");
  const Report report = make_report(answer, {});
  ASSERT_EQ(report.tables.size(), 1U);
  EXPECT_EQ(report.tables[0].columns, (std::vector<std::string>{"H", "bracket.above", "bracket.below"}));
  const std::string text = render_report(report);
  EXPECT_NE(text.find("fit.B:  0.4\n"), std::string::npos) << text;
  EXPECT_NE(text.find("phi_c:  0.843\n"), std::string::npos) << text;
}

TEST(Report, TablesFollowTheRequestedOrder) {
  const auto answer = nlohmann::json::parse(R"({"a": {"rows": [{"x": 1}]}, "b": {"rows": [{"y": 2}]}})");
  const Report report = make_report(answer, {}, {"b.rows", "a.rows"});
  ASSERT_EQ(report.tables.size(), 2U);
  EXPECT_EQ(report.tables[0].title, "b.rows");
  const std::string csv = render_report_csv(report);
  EXPECT_EQ(csv, "# b.rows\ny\n2\n\n# a.rows\nx\n1\n");
}

// Ranges travel as ranges: the server expands them (one expansion for every route).
TEST(SweepFlags, ListsSendRangesUnexpanded) {
  EXPECT_EQ(parse_value_list("0,1e-5:1e-3:3log", "--f"),
            nlohmann::json::parse(R"([0.0, {"min":1e-5,"max":1e-3,"count":3,"spacing":"log"}])"));
  EXPECT_EQ(parse_value_list("0.84:0.86:3lin", "--phi0"),
            nlohmann::json::parse(R"([{"min":0.84,"max":0.86,"count":3,"spacing":"lin"}])"));
  EXPECT_EQ(parse_integer_list("1,4:6:3lin", "--seeds"), (std::vector<std::int64_t>{1, 4, 5, 6}));
}

TEST(SweepFlags, ALoneRangeIsSentAsFRange) {
  SweepFlags flags;
  flags.phi0 = "0.85,0.86";
  flags.H = "20,40";
  flags.f = "1e-5:1e-3:12log";
  flags.settings = {"L=20", "stop={\"rule\":\"fixed\",\"time\":100}"};
  const auto request = sweep_request_from_flags(flags);
  EXPECT_EQ(request["phi0"], nlohmann::json::parse("[0.85, 0.86]"));
  EXPECT_EQ(request["H"], nlohmann::json::parse("[20.0, 40.0]"));
  EXPECT_EQ(request["f_range"], nlohmann::json::parse(R"({"min":1e-5,"max":1e-3,"count":12,"spacing":"log"})"));
  EXPECT_FALSE(request.contains("f"));
  EXPECT_EQ(request["defaults"]["L"], 20);
  EXPECT_EQ(request["defaults"]["stop"]["time"], 100);
}

TEST(SweepFlags, FcSearchSendsItsInterval) {
  SweepFlags flags;
  flags.phi0 = "0.85";
  flags.H = "20";
  flags.fc_search = true;
  EXPECT_EQ(sweep_request_from_flags(flags)["fc_search"], nlohmann::json::object());  // the server's defaults
  flags.ci = 0.1;
  const auto request = sweep_request_from_flags(flags);
  EXPECT_EQ(request["fc_search"], nlohmann::json::parse(R"({"ci": 0.1})"));
  EXPECT_FALSE(request.contains("f"));
}

TEST(SweepFlags, BadInputIsAUsageError) {
  auto code_of = [](const SweepFlags& flags) {
    try {
      sweep_request_from_flags(flags);
    } catch (const CliError& error) {
      return static_cast<int>(error.code());
    }
    return 0;
  };
  SweepFlags flags;
  flags.phi0 = "0.85";
  flags.H = "20";
  EXPECT_EQ(code_of(flags), k_exit_usage);  // no forces
  flags.f = "1e-5:1e-3";
  EXPECT_EQ(code_of(flags), k_exit_usage);  // no count
  flags.f = "0:1e-3:5log";
  EXPECT_EQ(code_of(flags), k_exit_usage);  // log from 0
  flags.f = "abc";
  EXPECT_EQ(code_of(flags), k_exit_usage);
  flags.f = "1e-4";
  flags.fc_search = true;
  EXPECT_EQ(code_of(flags), k_exit_usage);  // both
  flags.fc_search = false;
  flags.ci = 0.1;
  EXPECT_EQ(code_of(flags), k_exit_usage);  // an interval only a search has
  flags.ci.reset();
  flags.settings = {"L"};
  EXPECT_EQ(code_of(flags), k_exit_usage);
}

TEST(HttpErrors, MessageCarriesTheServersErrorAndField) {
  EXPECT_EQ(describe_http_error(400, R"({"error": "phi0 must be in (0, 0.95], got 1.2", "field": "phi0[0]"})"),
            "server refused the request (400 bad request): phi0 must be in (0, 0.95], got 1.2 (field 'phi0[0]')");
  EXPECT_EQ(describe_http_error(404, R"({"error": "no sweep 9", "field": null})"),
            "server refused the request (404 not found): no sweep 9");
  EXPECT_EQ(describe_http_error(502, "<html>\nbad\ngateway</html>"),
            "server error (502 bad gateway): <html> bad gateway</html>");
}

}  // namespace
}  // namespace jamflow::client
