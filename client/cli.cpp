// The `jamflow` verbs (CLI11): argument parsing, one request or poll loop per verb, output.
#include "cli.hpp"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include <CLI/CLI.hpp>

#include "api_client.hpp"
#include "continuum_output.hpp"
#include "plots.hpp"
#include "progress.hpp"
#include "report.hpp"
#include "slurm_launcher.hpp"
#include "svg_plot.hpp"
#include "sweep_request.hpp"
#include "watch.hpp"

namespace jamflow::client {
namespace {

enum class Format { table, json, csv };

struct GlobalOptions {
  std::string server = "http://127.0.0.1:8080";
  std::string token_file;
  int timeout_s = 30;
};

ApiClient make_api(const GlobalOptions& options) {
  ServerConfig config;
  config.url = options.server;
  config.timeout_s = options.timeout_s;
  if (!options.token_file.empty()) config.token = read_token_file(options.token_file);
  return ApiClient(config);
}

// Ids are positive integers (docs/api.md); refusing others here gives a clearer line than a 404.
std::string checked_id(const std::string& id) {
  const bool digits =
      !id.empty() && id.size() <= 18 && std::all_of(id.begin(), id.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || std::stoll(id) <= 0) {
    throw CliError(k_exit_usage, "sweep id must be a positive integer, got '" + id + "'");
  }
  return id;
}

std::string with_query(std::string path, const std::vector<std::pair<std::string, std::string>>& query) {
  char separator = '?';
  for (const auto& [key, value] : query) {
    if (value.empty()) continue;
    path += separator + key + "=" + url_encode(value);
    separator = '&';
  }
  return path;
}

std::string number_text(std::optional<double> value) {
  if (!value) return "";
  std::ostringstream s;
  s.precision(17);
  s << *value;
  return s.str();
}

// Three significant digits, the way a physicist quotes a measured force.
std::string short_number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", value);
  return text;
}

// "f_c = 1.65e-05 (95 %: 1.55e-05 to 1.74e-05, 14 runs over 9 seeds)" for an f50 search's series.
std::string f50_sentence(const nlohmann::json& s) {
  const std::string counts =
      std::to_string(s.value("runs", 0)) + " runs over " + std::to_string(s.value("seeds", 0)) + " seeds";
  if (!s.contains("f_c") || !s.at("f_c").is_number())
    return "no f_c yet (" + counts + "; " + s.value("reason", std::string()) + ")";
  std::string out = "f_c = " + short_number(s.at("f_c").get<double>()) +
                    " (95 %: " + short_number(s.at("ci_low").get<double>()) + " to " +
                    short_number(s.at("ci_high").get<double>()) + ", " + counts + ")";
  if (s.value("state", std::string()) != "converged") out += " [" + s.value("state", std::string()) + "]";
  if (s.contains("bounded") && s.at("bounded") == false)
    out += " not bounded: " + s.value("estimate_reason", std::string());
  return out;
}

void write_file(const std::string& path, const std::string& content) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw CliError(k_exit_usage, "cannot write '" + path + "'");
  file << content;
  file.close();
  if (!file) throw CliError(k_exit_usage, "cannot write '" + path + "'");
}

void add_format_flags(CLI::App* verb, Format& format) {
  verb->add_flag_callback(
      "--json", [&format] { format = Format::json; }, "print the server's JSON answer");
  verb->add_flag_callback(
      "--csv", [&format] { format = Format::csv; },
      "print CSV (several tables each start with a '# title' line; --table picks one)");
}

// Keeps the tables whose title contains `name` (all when empty); refuses a name that matches none.
Report select_tables(Report report, const std::string& name) {
  if (name.empty()) return report;
  std::vector<Table> kept;
  for (auto& table : report.tables) {
    if (table.title.find(name) != std::string::npos) kept.push_back(std::move(table));
  }
  if (kept.empty()) {
    std::string titles;
    for (const auto& table : report.tables) titles += (titles.empty() ? "" : ", ") + table.title;
    throw CliError(k_exit_usage, "no table named '" + name + "' (tables: " + (titles.empty() ? "none" : titles) + ")");
  }
  report.tables = std::move(kept);
  return report;
}

void print_answer(std::ostream& out, const nlohmann::json& answer, Format format, const Report& report) {
  switch (format) {
    case Format::json: out << answer.dump(2) << "\n"; break;
    case Format::csv: out << render_report_csv(report); break;
    case Format::table: out << render_report(report); break;
  }
}

// ---- pressure: points per H, one fit line per H, and the combined fit ----

Report pressure_report(const nlohmann::json& answer) {
  Report report;
  std::vector<Record> points;
  std::vector<Record> fits;
  auto add_group = [&](const nlohmann::json& group, const nlohmann::json& H) {
    if (group.contains("points") && group["points"].is_array()) {
      for (const auto& record : flatten_records(group["points"])) {
        Record with_h = {{"H", H}};
        with_h.insert(with_h.end(), record.begin(), record.end());
        points.push_back(std::move(with_h));
      }
    }
    Record fit = {{"H", H}};
    for (const char* part : {"fit", "threshold"}) {
      if (!group.contains(part) || !group[part].is_object()) continue;
      nlohmann::json wrapped = nlohmann::json::array({nlohmann::json{{part, group[part]}}});
      for (const auto& record : flatten_records(wrapped)) fit.insert(fit.end(), record.begin(), record.end());
    }
    if (fit.size() > 1) fits.push_back(std::move(fit));
  };
  // Groups per H are the arrays of objects that carry an H; "combined" is one more fit line.
  for (const auto& [key, value] : answer.items()) {
    if (value.is_array()) {
      for (const auto& group : value) {
        if (group.is_object() && group.contains("H")) add_group(group, group["H"]);
      }
    } else if (value.is_primitive()) {
      report.notes.emplace_back(key, cell_text(value));
    }
  }
  if (answer.contains("combined") && answer["combined"].is_object()) {
    add_group(nlohmann::json{{"fit", answer["combined"].value("fit", nlohmann::json())},
                             {"threshold", answer["combined"].value("threshold", nlohmann::json())}},
              "all");
  }
  // Short column names: "fit.B" is "B", "threshold.phi_c" is "threshold_phi_c".
  for (auto& fit : fits) {
    for (auto& [name, value] : fit) {
      if (name.rfind("fit.", 0) == 0) name = name.substr(4);
      std::replace(name.begin(), name.end(), '.', '_');
    }
  }
  const std::vector<std::string> fit_columns = {"H",
                                                "ok",
                                                "model",
                                                "B",
                                                "B_err",
                                                "B_interval95_low",
                                                "B_interval95_high",
                                                "C",
                                                "phi_c",
                                                "phi_c_err",
                                                "phi_c_interval95_low",
                                                "phi_c_interval95_high",
                                                "levels_used",
                                                "points_used",
                                                "range_min",
                                                "range_max",
                                                "residual_rms",
                                                "threshold_state",
                                                "threshold_phi_c",
                                                "threshold_phi0_below",
                                                "threshold_phi0_above",
                                                "reason"};
  Table fit_table = records_table(fits, fit_columns);
  fit_table.title =
      "pressure fit P = B (phi0 - phi_c) + C (phi0 - phi_c)^2 (B: the slope at phi_c; the API's rule_fit), levels "
      "where every point has P > 1e-5, 95 % intervals; threshold rule phi_c: smallest phi0 with P > 1e-5";
  // phi_c(H) = phi_c_inf - c/H over the per-H fits, as notes.
  if (answer.contains("finite_size") && answer["finite_size"].is_object()) {
    nlohmann::json finite = answer["finite_size"];
    finite.erase("channels");  // the per-H phi_c it fits are the fit table's rows
    const auto records = flatten_records(nlohmann::json::array({nlohmann::json{{"finite_size", finite}}}));
    for (const auto& [name, value] : records.empty() ? Record{} : records.front()) {
      report.notes.emplace_back(name, cell_text(value));
    }
  }
  const std::string source = answer.value("source", std::string("static"));
  Table point_table = records_table(points, {"H", "phi0", "phi0_requested", "P", "P_err", "seed", "job_id", "stop_rule",
                                             "P_arrested", "arrested_job_id"});
  point_table.title = source == "arrested" ? "plate pressure P at f = 0: the dynamic runs that arrested"
                                           : "plate pressure P at f = 0: static Pi of the FIRE-relaxed packing "
                                             "(P_arrested: the family's dynamic f = 0 run where it arrested)";
  std::vector<Record> moving;
  if (answer.contains("moving") && answer["moving"].is_array()) moving = flatten_records(answer["moving"]);
  Table moving_table =
      records_table(moving, {"job_id", "H", "phi0", "seed", "status", "stop_reason", "Q", "Q_threshold", "P"});
  moving_table.title = "f = 0 runs still moving at their end (left out of every fit)";
  report.tables.push_back(std::move(fit_table));
  report.tables.push_back(std::move(point_table));
  if (!moving.empty()) report.tables.push_back(std::move(moving_table));
  return report;
}

// ---- verbs ----

struct Verbs {
  GlobalOptions global;
  Format format = Format::table;
  std::string id;
  std::string table_name;
  std::optional<double> phi_c;
  std::optional<double> eps_max;
  // Where /collapse takes phi_c and which other sweeps join its tables (docs/api.md).
  std::string pressure_sweep;
  std::string with_sweeps;
  bool phi_c_per_H = false;     // explicit; each H's own phi_c is the server's default
  bool phi_c_combined = false;  // ?phi_c_per_H=false: the combined fit's phi_c for every H
  std::optional<double> fit_min;
  std::string pressure_source;  // pressure: ?source= (empty: the server's default, static)
  std::optional<double> fit_max;
  // submit
  std::string sweep_file;
  SweepFlags sweep_flags;
  std::string f_text;
  std::optional<std::string> name_text;
  std::optional<std::string> seeds_text;
  bool dry_run = false;
  // watch
  WatchOptions watch;
  bool no_tty = false;
  // plot
  std::string plot_kind;
  std::string plot_out;
  std::optional<double> plot_phi0;
  std::optional<double> plot_H;
  int plot_max_jobs = 12;
  // jobs
  std::string job_states;
  // slurm
  PilotArray pilots;
  // model, continuum (docs/continuum.md)
  nlohmann::json model_body = nlohmann::json::object();
  std::optional<double> model_eps;
  bool model_profile = false;
  std::string continuum_use;
  std::string continuum_slip;
  std::optional<double> continuum_min_I;
  std::string mu_s_from;  // submit --fc-search: first bracket from this sweep's fitted model
};

void add_collapse_source_options(CLI::App* verb, Verbs& v) {
  verb->add_option("--pressure-sweep", v.pressure_sweep, "collapse: take phi_c and B from this sweep's pressure fit");
  verb->add_option("--with", v.with_sweeps, "collapse: other sweeps whose points join the tables: 7,8");
  auto* per_H = verb->add_flag("--phi-c-per-H", v.phi_c_per_H,
                               "collapse: scale each H with its own pressure fit's phi_c (the default)");
  verb->add_flag("--phi-c-combined", v.phi_c_combined,
                 "collapse: scale every H with the combined pressure fit's phi_c (no one channel's)")
      ->excludes(per_H);
}

// The f_c search brackets from f_est = 2 mu_s Pi(phi0)/(rho_s phi0 H), which is exactly the
// continuum model's f_c (Eq:fc: it depends on mu_s and Pi only); with a fitted model, mu_s is
// its fitted value (GET /v1/sweeps/{id}/continuum).
void apply_fitted_mu_s(const ApiClient& api, const std::string& sweep, nlohmann::json& request, std::ostream& err) {
  if (!request.is_object() || !request.contains("fc_search")) {
    throw CliError(k_exit_usage, "--mu-s-from needs an f_c search (--fc-search or a request with fc_search)");
  }
  const auto answer = api.get("/v1/sweeps/" + checked_id(sweep) + "/continuum");
  const auto& fit = answer.at("fit");
  if (!fit.value("ok", false)) {
    throw CliError(k_exit_usage,
                   "sweep " + sweep + " has no fitted continuum model: " + fit.value("reason", std::string()));
  }
  const double mu_s = fit.at("mu_s").get<double>();
  request["fc_search"]["mu_s"] = mu_s;
  err << "f_c search brackets from the continuum model fitted to sweep " << sweep << ": mu_s = " << mu_s << " +- "
      << fit.at("mu_s_err").get<double>() << "\n";
}

int submit(Verbs& v, std::ostream& out, std::ostream& err) {
  nlohmann::json request;
  const bool has_flags =
      !v.sweep_flags.phi0.empty() || !v.sweep_flags.H.empty() || !v.f_text.empty() || v.sweep_flags.fc_search;
  if (!v.sweep_file.empty()) {
    if (has_flags) throw CliError(k_exit_usage, "give either a sweep file or --phi0/--H/--f flags, not both");
    request = sweep_request_from_file(v.sweep_file);
  } else {
    if (!v.f_text.empty()) v.sweep_flags.f = v.f_text;
    v.sweep_flags.name = v.name_text;
    v.sweep_flags.seeds = v.seeds_text;
    request = sweep_request_from_flags(v.sweep_flags);
  }
  if (!v.mu_s_from.empty()) apply_fitted_mu_s(make_api(v.global), v.mu_s_from, request, err);
  if (v.dry_run) {
    out << request.dump(2) << "\n";
    return k_exit_ok;
  }
  const auto answer = make_api(v.global).post("/v1/sweeps", request);
  if (v.format == Format::json) {
    out << answer.dump(2) << "\n";
    return k_exit_ok;
  }
  if (!answer.is_object() || !answer.contains("id"))
    throw CliError(k_exit_server, "the server's answer has no sweep id");
  out << cell_text(answer["id"]) << "\n";
  err << "submitted sweep " << cell_text(answer["id"]) << ": " << cell_text(answer.value("jobs", nlohmann::json()))
      << " jobs, " << cell_text(answer.value("reused", nlohmann::json())) << " already known\n";
  return k_exit_ok;
}

int status(Verbs& v, std::ostream& out) {
  const ApiClient api = make_api(v.global);
  if (v.id.empty()) {
    const auto answer = api.get("/v1/sweeps");
    // One line per sweep: the request and the raw counts are too wide for a table.
    std::vector<Record> records;
    if (answer.contains("sweeps") && answer["sweeps"].is_array()) {
      for (const auto& sweep : answer["sweeps"]) {
        Record r;
        for (const char* key : {"id", "name", "kind", "priority"})
          r.emplace_back(key, sweep.value(key, nlohmann::json()));
        if (sweep.contains("counts") && sweep["counts"].is_object()) {
          for (const char* state : {"total", "queued", "running", "done", "failed", "cancelled"}) {
            r.emplace_back(state, sweep["counts"].value(state, nlohmann::json()));
          }
        }
        r.emplace_back("progress", sweep.value("progress", nlohmann::json()));
        r.emplace_back("eta", format_duration(sweep.contains("eta_s") && sweep["eta_s"].is_number()
                                                  ? std::optional<double>(sweep["eta_s"].get<double>())
                                                  : std::nullopt));
        records.push_back(std::move(r));
      }
    }
    Report report;
    report.tables.push_back(records_table(records, {}));
    if (v.format == Format::json) {
      out << answer.dump(2) << "\n";
    } else if (v.format == Format::csv) {
      out << render_report_csv(report);
    } else if (records.empty()) {
      out << "no sweeps yet\n";
    } else {
      out << render_aligned(report.tables.front());
    }
    return k_exit_ok;
  }
  const auto answer = api.get("/v1/sweeps/" + checked_id(v.id));
  const auto p = parse_sweep_progress(answer);
  if (v.format == Format::json) {
    out << answer.dump(2) << "\n";
    return k_exit_ok;
  }
  auto count = [&](const char* state) {
    const auto it = p.counts.find(state);
    return it == p.counts.end() ? std::int64_t{0} : it->second;
  };
  const auto number = [&](const char* key) {
    return answer.contains(key) && answer[key].is_number() ? std::optional<double>(answer[key].get<double>())
                                                           : std::nullopt;
  };
  Record r = {
      {"id", answer.value("id", nlohmann::json())},
      {"name", answer.value("name", nlohmann::json())},
      {"kind", answer.value("kind", nlohmann::json())},
      {"priority", answer.value("priority", nlohmann::json())},
      {"total", p.total},
      {"queued", count("queued")},
      {"running", count("running")},
      {"done", count("done")},
      {"failed", count("failed")},
      {"cancelled", count("cancelled")},
      {"progress", answer.value("progress", nlohmann::json())},
      {"particle_steps_done", answer.value("particle_steps_done", nlohmann::json())},
      {"particle_steps_remaining_estimate", answer.value("particle_steps_remaining_estimate", nlohmann::json())},
      {"eta_s", answer.value("eta_s", nlohmann::json())}};
  if (v.format == Format::csv) {
    out << render_csv(records_table({r}, {}));
    return k_exit_ok;
  }
  std::string children;
  for (const auto& child : answer.value("children", nlohmann::json::array())) {
    children += (children.empty() ? "" : ", ") + cell_text(child);
  }
  out << "sweep " << p.id << " \"" << p.name << "\" (" << p.kind << ", priority "
      << cell_text(answer.value("priority", nlohmann::json())) << ")"
      << (answer.contains("cancelled_at") && !answer["cancelled_at"].is_null() ? ", cancelled" : "") << "\n"
      << "  jobs:          " << count("done") << " done, " << count("running") << " running, " << count("queued")
      << " queued, " << count("failed") << " failed, " << count("cancelled") << " cancelled, of " << p.total << "\n"
      << "  progress:      " << format_number(100.0 * answer.value("progress", 0.0), 3) << " %\n"
      << "  particle-steps " << format_number(number("particle_steps_done").value_or(0.0), 3) << " done, "
      << (number("particle_steps_remaining_estimate") ? format_number(*number("particle_steps_remaining_estimate"), 3)
                                                      : std::string("unknown"))
      << " remaining (estimate)\n"
      << "  eta:           " << format_duration(number("eta_s")) << "\n";
  if (!children.empty()) out << "  child sweeps:  " << children << "\n";
  return k_exit_ok;
}

void collect_job_ids(const nlohmann::json& doc, std::set<std::int64_t>& ids) {
  if (doc.is_object()) {
    for (const auto& [key, value] : doc.items()) {
      if (key == "job_id" && value.is_number_integer()) ids.insert(value.get<std::int64_t>());
      collect_job_ids(value, ids);
    }
  } else if (doc.is_array()) {
    for (const auto& value : doc) collect_job_ids(value, ids);
  }
}

// The job ids a sweep's answers mention: flux points (f > 0) and pressure points (f = 0),
// i.e. the finished jobs that have a result.
std::vector<std::int64_t> finished_job_ids(const ApiClient& api, const std::string& id) {
  std::set<std::int64_t> ids;
  collect_job_ids(api.get("/v1/sweeps/" + id + "/flux"), ids);
  collect_job_ids(api.get("/v1/sweeps/" + id + "/pressure"), ids);
  return {ids.begin(), ids.end()};
}

// Every job of the sweep (GET /v1/sweeps/{id}/jobs): its state, the reason of a failed one,
// and the key result fields of a finished one. --state passes a comma-separated list of
// states through to the server, which refuses unknown ones.
int jobs(Verbs& v, std::ostream& out, std::ostream& err) {
  const ApiClient api = make_api(v.global);
  const std::string id = checked_id(v.id);
  const auto answer = api.get(with_query("/v1/sweeps/" + id + "/jobs", {{"state", v.job_states}}));
  if (v.format == Format::json) {
    out << answer.dump(2) << "\n";
    return k_exit_ok;
  }
  if (!answer.is_object() || !answer.contains("jobs") || !answer["jobs"].is_array())
    throw CliError(k_exit_server, "the server's answer has no job list");
  std::vector<Record> records;
  std::map<std::string, std::int64_t> by_state;
  for (const auto& job : answer["jobs"]) {
    Record r;
    for (const char* key : {"job_id", "state", "phi0", "H", "f", "seed", "attempts", "status", "Q", "Q_err", "reason"})
      r.emplace_back(key, job.value(key, nlohmann::json()));
    ++by_state[job.value("state", std::string("?"))];
    records.push_back(std::move(r));
  }
  Report report;
  report.tables.push_back(records_table(records, {}));
  if (v.format == Format::csv) {
    out << render_report_csv(report);
  } else if (records.empty()) {
    out << (v.job_states.empty() ? std::string("no jobs\n") : "no jobs in state " + v.job_states + "\n");
  } else {
    out << render_aligned(report.tables.front());
  }
  // A one-line tally on stderr, so that stdout stays the table.
  std::string tally;
  for (const char* state : {"queued", "running", "done", "failed", "cancelled"}) {
    if (by_state.count(state)) tally += (tally.empty() ? "" : ", ") + std::to_string(by_state[state]) + " " + state;
  }
  if (!records.empty()) err << records.size() << " job(s): " << tally << "\n";
  return k_exit_ok;
}

int watch(Verbs& v, std::ostream& out) {
  WatchOptions options = v.watch;
  options.terminal = !v.no_tty && &out == &std::cout && ::isatty(STDOUT_FILENO) == 1;
  const ApiClient api = make_api(v.global);
  checked_id(v.id);
  return watch_sweep(api, v.id, options, out);
}

// The query of GET /v1/sweeps/{id}/collapse from the verb's options (empty values are left out).
std::vector<std::pair<std::string, std::string>> collapse_query(const Verbs& v, bool with_eps_max) {
  std::vector<std::pair<std::string, std::string>> query = {{"phi_c", number_text(v.phi_c)}};
  if (with_eps_max) query.emplace_back("eps_max", number_text(v.eps_max));
  if (!v.pressure_sweep.empty()) query.emplace_back("pressure_sweep", checked_id(v.pressure_sweep));
  if (!v.with_sweeps.empty()) query.emplace_back("with", v.with_sweeps);
  if (v.phi_c_per_H) query.emplace_back("phi_c_per_H", "true");
  if (v.phi_c_combined) query.emplace_back("phi_c_per_H", "false");
  return query;
}

int analysis_verb(Verbs& v, const std::string& endpoint, std::ostream& out) {
  const ApiClient api = make_api(v.global);
  std::string path = "/v1/sweeps/" + checked_id(v.id) + "/" + endpoint;
  if (endpoint == "collapse") path = with_query(path, collapse_query(v, true));
  if (endpoint == "pressure")
    path = with_query(
        path,
        {{"fit_min", number_text(v.fit_min)}, {"fit_max", number_text(v.fit_max)}, {"source", v.pressure_source}});
  const auto answer = api.get(path);
  Report report;
  if (endpoint == "pressure") {
    report = pressure_report(answer);
  } else if (endpoint == "fc") {
    report = make_report(answer, {"phi0", "phi0_requested", "H", "state", "f_c", "f_low", "f_high", "Q_threshold"},
                         {"series", "search.series"});
    // The points behind each f_c are what `jamflow flux` shows; keep the f_c table readable.
    for (auto& table : report.tables) {
      if (table.title != "series") continue;
      std::vector<Record> records;
      for (const auto& s : answer.value("series", nlohmann::json::array())) {
        Record r;
        for (const char* key : {"phi0", "phi0_requested", "H", "state", "f_c", "f_low", "f_high", "Q_threshold"}) {
          if (s.contains(key)) r.emplace_back(key, s[key]);
        }
        records.push_back(std::move(r));
      }
      table = records_table(records, {});
      table.title = "f_c per (phi0, H)";
    }
    // A search's series: f_c with its 95 % interval over fresh seeds, one line each, and a
    // table of the estimate; every run (samples) is --json's.
    for (auto& table : report.tables) {
      if (table.title != "search.series") continue;
      std::vector<Record> records;
      for (const auto& s : answer.at("search").value("series", nlohmann::json::array())) {
        report.notes.emplace_back("phi0 " + short_number(s.at("phi0")) + ", H " + short_number(s.at("H")),
                                  f50_sentence(s));
        Record r;
        for (const char* key :
             {"phi0", "H", "state", "f_c", "ci_low", "ci_high", "w", "runs", "seeds", "jobs", "reason"}) {
          if (s.contains(key)) r.emplace_back(key, s[key]);
        }
        records.push_back(std::move(r));
      }
      table = records_table(records, {});
      table.title = "f_c search per (phi0, H): f_50 over fresh seeds with its 95 % interval";
    }
  } else if (endpoint == "collapse") {
    report = make_report(answer,
                         {"phi0", "phi0_requested", "H", "f", "Q", "phi0_minus_phi_c", "f_c", "f_c_ci_low",
                          "f_c_ci_high", "f_c_rule", "fc_H", "mu_s", "x", "y"},
                         {"fc_scaling.rows", "flux_scaling.rows"});
    for (auto& table : report.tables) {
      if (table.title == "fc_scaling.rows") table.title = "f_c scaling (Eq:scaling_fc): f_c H = F(phi0 - phi_c)";
      if (table.title == "flux_scaling.rows") {
        table.title = "flux scaling (Eq:scaling): y = Q/(H^2 sqrt(phi0 - phi_c)) against x = f H/(phi0 - phi_c)";
      }
    }
    // The quality definitions are long sentences; they belong to --json and the docs.
    std::erase_if(report.notes, [](const auto& note) { return note.first.ends_with("definition"); });
  } else {
    report = make_report(answer, preferred_columns());
  }
  report = select_tables(std::move(report), v.table_name);
  print_answer(out, answer, v.format, report);
  return k_exit_ok;
}

// `jamflow model`: POST /v1/continuum; with --eps the force is f_c (1 + eps), f_c from a first
// request at f = 0.
int model(Verbs& v, std::ostream& out) {
  const ApiClient api = make_api(v.global);
  nlohmann::json body = v.model_body;
  if (!body.contains("B")) body["B"] = 0.4;  // the paper's (Appendix A)
  if (!body.contains("phi_c")) body["phi_c"] = 0.843;
  if (v.model_eps) {
    if (body.contains("f")) throw CliError(k_exit_usage, "give either --f or --eps, not both");
    body["f"] = 0.0;
    const double f_c = api.post("/v1/continuum", body).at("f_c").get<double>();
    body["f"] = f_c * (1.0 + *v.model_eps);
  } else if (!body.contains("f")) {
    throw CliError(k_exit_usage, "--f or --eps is required");
  }
  const auto answer = api.post("/v1/continuum", body);
  print_answer(out, answer, v.format, select_tables(model_report(answer, v.model_profile), v.table_name));
  return k_exit_ok;
}

std::string continuum_path(const Verbs& v) {
  return with_query("/v1/sweeps/" + checked_id(v.id) + "/continuum",
                    {{"use", v.continuum_use}, {"min_I", number_text(v.continuum_min_I)}, {"slip", v.continuum_slip}});
}

int continuum(Verbs& v, std::ostream& out) {
  const auto answer = make_api(v.global).get(continuum_path(v));
  print_answer(out, answer, v.format, select_tables(continuum_report(answer), v.table_name));
  return k_exit_ok;
}

int plot(Verbs& v, std::ostream& err) {
  const ApiClient api = make_api(v.global);
  const std::string base = "/v1/sweeps/" + checked_id(v.id);
  Plot figure;
  if (v.plot_kind == "flux") {
    figure = flux_plot(api.get(base + "/flux"));
  } else if (v.plot_kind == "fc") {
    figure = fc_plot(api.get(base + "/fc"));
  } else if (v.plot_kind == "pressure") {
    figure = pressure_plot(api.get(base + "/pressure"), v.phi_c);
  } else if (v.plot_kind == "continuum" || v.plot_kind == "continuum-rheology") {
    const auto answer = api.get(continuum_path(v));
    figure = v.plot_kind == "continuum" ? continuum_flux_plot(answer) : continuum_rheology_plot(answer);
  } else if (v.plot_kind == "collapse" || v.plot_kind == "fc-collapse") {
    const auto answer = api.get(with_query(base + "/collapse", collapse_query(v, false)));
    figure = v.plot_kind == "collapse" ? flux_collapse_plot(answer) : fc_collapse_plot(answer);
  } else {
    std::vector<nlohmann::json> chosen;
    for (const auto job_id : finished_job_ids(api, v.id)) {
      auto job = api.get("/v1/jobs/" + std::to_string(job_id));
      const auto scene = job.value("scene", nlohmann::json::object());
      const double f = scene.value("f", 0.0);
      if (f <= 0) continue;  // pressure jobs do not flow
      if (v.plot_phi0 && std::abs(scene.value("phi0", 0.0) - *v.plot_phi0) > 1e-9) continue;
      if (v.plot_H && std::abs(scene.value("H", 0.0) - *v.plot_H) > 1e-9) continue;
      chosen.push_back(std::move(job));
      if (static_cast<int>(chosen.size()) >= v.plot_max_jobs) break;
    }
    figure = profile_plot(chosen);
  }
  write_file(v.plot_out, render_svg(figure));
  std::size_t points = 0;
  for (const auto& s : figure.series) points += s.points.size();
  err << "wrote " << v.plot_out << " (" << figure.series.size() << " series, " << points << " points)\n";
  return k_exit_ok;
}

int cancel(Verbs& v, std::ostream& out) {
  const auto answer = make_api(v.global).del("/v1/sweeps/" + checked_id(v.id));
  if (v.format == Format::json) {
    out << answer.dump(2) << "\n";
    return k_exit_ok;
  }
  out << "sweep " << v.id << ": " << cell_text(answer.value("cancelled", nlohmann::json()))
      << " queued job(s) cancelled, " << cell_text(answer.value("stopping", nlohmann::json()))
      << " running job(s) stopping, " << cell_text(answer.value("kept", nlohmann::json()))
      << " kept for other sweeps\n";
  return k_exit_ok;
}

std::string one_line(std::string text) {
  for (char& c : text) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  if (!text.empty()) text[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(text[0])));
  return text;
}

}  // namespace

int run(int argc, char** argv, std::ostream& out, std::ostream& err) {
  Verbs v;
  CLI::App app{"jamflow: submit granular-flow sweeps to a jamflow-server and read back Q(f), f_c, phi_c "
               "and the scaling collapses"};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", "jamflow 0.1.0");
  app.add_option("--server", v.global.server, "server address, http://HOST:PORT")
      ->envname("JAMFLOW_SERVER")
      ->capture_default_str();
  app.add_option("--token-file", v.global.token_file, "file holding the bearer token for POST and DELETE")
      ->envname("JAMFLOW_TOKEN_FILE");
  app.add_option("--timeout", v.global.timeout_s, "seconds to wait for the server")
      ->check(CLI::Range(1, 3600))
      ->capture_default_str();

  CLI::App* submit_verb = app.add_subcommand("submit", "submit a sweep (a JSON file or flags); prints its id");
  submit_verb->add_option("sweep", v.sweep_file, "sweep request JSON (schema/sweep.schema.json)")
      ->check(CLI::ExistingFile);
  submit_verb->add_option("--phi0", v.sweep_flags.phi0, "packing fractions: 0.85,0.86 or 0.84:0.88:5lin");
  submit_verb->add_option("--H", v.sweep_flags.H, "plate distances: 20,40");
  submit_verb->add_option("--f", v.f_text, "forces: 0,1e-4 or 1e-5:1e-3:12log (both ends included)");
  submit_verb->add_flag("--fc-search", v.sweep_flags.fc_search, "search f_c adaptively instead of a force grid");
  submit_verb->add_option("--ci", v.sweep_flags.ci,
                          "the f_c search stops when f_c's 95 % interval has this relative half-width (default 0.1)");
  submit_verb->add_option("--mu-s-from", v.mu_s_from,
                          "f_c search: first bracket from this sweep's fitted continuum model");
  submit_verb->add_option("--set", v.sweep_flags.settings, "scene default FIELD=VALUE, repeatable: --set L=20");
  submit_verb->add_option("--name", v.name_text, "sweep name");
  submit_verb->add_option("--seeds", v.seeds_text, "seeds: 1,2,3");
  submit_verb->add_option("--priority", v.sweep_flags.priority, "0..1000, higher runs first");
  submit_verb->add_flag("--dry-run", v.dry_run, "print the request instead of sending it");
  submit_verb->add_flag_callback(
      "--json", [&v] { v.format = Format::json; }, "print the server's JSON answer");

  CLI::App* status_verb = app.add_subcommand("status", "all sweeps, or one sweep's counts, progress and eta");
  status_verb->add_option("id", v.id, "sweep id");
  add_format_flags(status_verb, v.format);

  CLI::App* jobs_verb =
      app.add_subcommand("jobs", "every job of a sweep with its state, the reason of failed ones, and results");
  jobs_verb->add_option("id", v.id, "sweep id")->required();
  jobs_verb->add_option("--state", v.job_states, "only these states: queued,running,done,failed,cancelled");
  add_format_flags(jobs_verb, v.format);

  CLI::App* watch_verb = app.add_subcommand("watch", "follow a sweep until it ends (progress bar on a terminal)");
  watch_verb->add_option("id", v.id, "sweep id")->required();
  watch_verb->add_option("--interval", v.watch.interval_s, "seconds between polls")
      ->check(CLI::Range(0.05, 3600.0))
      ->capture_default_str();
  watch_verb->add_option("--log-every", v.watch.log_every_s, "without a terminal: seconds between lines")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  watch_verb->add_flag("--no-tty", v.no_tty, "plain lines even on a terminal");

  struct AnalysisVerb {
    const char* name;
    const char* help;
  };
  std::vector<std::pair<CLI::App*, std::string>> analysis_verbs;
  for (const AnalysisVerb& a : {AnalysisVerb{"flux", "Q(f) points per (phi0, H)"},
                                AnalysisVerb{"fc", "f_c per (phi0, H) by the paper's rule Q > 1e-4 H^2"},
                                AnalysisVerb{"pressure", "P(phi0) at f = 0 and the fit P = B (phi0 - phi_c)"},
                                AnalysisVerb{"collapse", "both scaling tables (Eq:scaling_fc and Eq:scaling)"}}) {
    CLI::App* verb = app.add_subcommand(a.name, a.help);
    verb->add_option("id", v.id, "sweep id")->required();
    add_format_flags(verb, v.format);
    verb->add_option("--table", v.table_name, "only the table whose title contains this text");
    if (std::string(a.name) == "collapse") {
      verb->add_option("--phi-c", v.phi_c, "phi_c to scale with (default: the sweep's pressure fit)");
      verb->add_option("--eps-max", v.eps_max, "onset window of the alpha, beta fit: (f - f_c)/f_c <= eps_max");
      add_collapse_source_options(verb, v);
    }
    if (std::string(a.name) == "pressure") {
      verb->add_option("--fit-min", v.fit_min, "fit only phi0 >= this");
      verb->add_option("--fit-max", v.fit_max, "fit only phi0 <= this");
      verb->add_option("--source", v.pressure_source,
                       "static (default: Pi of the FIRE-relaxed packing) or arrested (f = 0 runs that arrested)");
    }
    analysis_verbs.emplace_back(verb, a.name);
  }

  CLI::App* plot_verb = app.add_subcommand("plot", "write an SVG plot of a sweep");
  plot_verb->add_option("id", v.id, "sweep id")->required();
  plot_verb
      ->add_option("kind", v.plot_kind,
                   "flux | fc | pressure | collapse | fc-collapse | profile | continuum | continuum-rheology")
      ->required()
      ->check(CLI::IsMember(
          {"flux", "fc", "pressure", "collapse", "fc-collapse", "profile", "continuum", "continuum-rheology"}));
  plot_verb->add_option("-o,--out", v.plot_out, "SVG file to write")->required();
  plot_verb->add_option("--phi-c", v.phi_c, "phi_c for collapse and pressure plots");
  add_collapse_source_options(plot_verb, v);
  plot_verb->add_option("--phi0", v.plot_phi0, "profile: only this phi0");
  plot_verb->add_option("--H", v.plot_H, "profile: only this H");
  plot_verb->add_option("--max-jobs", v.plot_max_jobs, "profile: at most this many jobs")->check(CLI::Range(1, 100));

  CLI::App* model_verb = app.add_subcommand("model", "solve the continuum model of section IV (POST /v1/continuum)");
  for (const auto& [flag, key, help] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"--mu-s", "mu_s", "static yield coefficient (required)"},
           {"--mu-2", "mu_2", "limiting friction, > mu_s (required)"},
           {"--I-0", "I_0", "I_0 of Eq:mcI (required)"},
           {"--B", "B", "Pi = B (phi - phi_c) (default 0.4, the paper's)"},
           {"--phi-c", "phi_c", "jamming fraction (default 0.843, the paper's)"},
           {"--phi0", "phi0", "mean packing fraction (required)"},
           {"--H", "H", "plate distance (required)"},
           {"--f", "f", "body force per mass (or --eps)"},
           {"--rho-s", "rho_s", "solid density (default 4/pi)"},
           {"--d", "d", "mean diameter in I (default (1 + 1.4)/2)"},
           {"--dilatancy", "dilatancy", "b of phi = Pi^-1(p) - b I (default 0: uniform phi)"}}) {
    model_verb->add_option_function<double>(
        flag, [&v, key = key](double x) { v.model_body[key] = x; }, help);
  }
  model_verb->add_option("--eps", v.model_eps, "force as (f - f_c)/f_c instead of --f");
  model_verb->add_flag("--profile", v.model_profile, "also print the profile table");
  add_format_flags(model_verb, v.format);
  model_verb->add_option("--table", v.table_name, "only the table whose title contains this text");

  CLI::App* continuum_verb =
      app.add_subcommand("continuum", "fit mu_s, mu_2, I_0 of the continuum model to a sweep; predicted f_c and Q(f)");
  continuum_verb->add_option("id", v.id, "sweep id")->required();
  continuum_verb->add_option("--use", v.continuum_use, "data to fit: all (default), flux, rheology")
      ->check(CLI::IsMember({"all", "flux", "rheology"}));
  continuum_verb->add_option("--min-I", v.continuum_min_I, "local points need I >= this (default 1e-3)");
  continuum_verb
      ->add_option("--slip", v.continuum_slip, "none (Eq:BC, default) or measured: each run's wall velocity as the BC")
      ->check(CLI::IsMember({"none", "measured"}));
  add_format_flags(continuum_verb, v.format);
  continuum_verb->add_option("--table", v.table_name, "only the table whose title contains this text");
  plot_verb->add_option("--use", v.continuum_use, "continuum plots: data to fit (all, flux, rheology)")
      ->check(CLI::IsMember({"all", "flux", "rheology"}));
  plot_verb->add_option("--slip", v.continuum_slip, "continuum plots: none or measured (see jamflow continuum)")
      ->check(CLI::IsMember({"none", "measured"}));

  CLI::App* cancel_verb = app.add_subcommand("cancel", "cancel a sweep's queued jobs and stop its running ones");
  cancel_verb->add_option("id", v.id, "sweep id")->required();
  cancel_verb->add_flag_callback(
      "--json", [&v] { v.format = Format::json; }, "print the server's JSON answer");

  CLI::App* slurm_verb = app.add_subcommand("slurm", "SLURM pilots that lease a sweep's jobs over HTTP");
  slurm_verb->require_subcommand(1);
  CLI::App* slurm_submit = slurm_verb->add_subcommand("submit", "submit an sbatch array of worker pilots");
  slurm_submit->add_option("id", v.pilots.sweep_id, "sweep id")->required();
  slurm_submit->add_option("--nodes", v.pilots.nodes, "array tasks (one node and one pilot each)")
      ->required()
      ->check(CLI::Range(1, 10000));
  slurm_submit->add_option("--time", v.pilots.walltime, "walltime of each pilot, [D-]HH:MM:SS")->required();
  slurm_submit->add_option("--partition", v.pilots.partition, "sbatch --partition");
  slurm_submit->add_option("--account", v.pilots.account, "sbatch --account");
  slurm_submit->add_option("--procs-per-node", v.pilots.procs_per_node, "worker processes per pilot")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  slurm_submit
      ->add_option("--signal-seconds", v.pilots.signal_seconds,
                   "SIGTERM this long before walltime, to checkpoint and release (sbatch --signal=B:TERM@S)")
      ->capture_default_str();
  v.pilots.worker = default_worker();
  slurm_submit
      ->add_option("--worker", v.pilots.worker,
                   "jamflow-worker as the compute nodes find it (default: the one beside this jamflow)")
      ->capture_default_str();
  slurm_submit->add_option("--worker-options", v.pilots.worker_options,
                           "appended verbatim to each pilot's jamflow-worker command");
  slurm_submit->add_option("--dir", v.pilots.work_dir, "folder for the script, pilot logs and result spools")
      ->capture_default_str();
  slurm_submit->add_flag("--dry-run", v.dry_run, "print the sbatch script instead of submitting it");
  CLI::App* slurm_status = slurm_verb->add_subcommand("status", "the sweep's pilots (squeue) beside its progress");
  slurm_status->add_option("id", v.id, "sweep id")->required();
  slurm_status->add_option("--dir", v.pilots.work_dir, "the folder given to slurm submit (pilot logs)")
      ->capture_default_str();
  CLI::App* slurm_cancel = slurm_verb->add_subcommand("cancel", "scancel every pilot of the sweep");
  slurm_cancel->add_option("id", v.id, "sweep id")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return k_exit_ok;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return k_exit_ok;
  } catch (const CLI::CallForVersion&) {
    out << "jamflow 0.1.0\n";
    return k_exit_ok;
  } catch (const CLI::ParseError& error) {
    err << "jamflow: " << one_line(error.what()) << " (see jamflow --help)\n";
    return k_exit_usage;
  }
  // A subcommand's --help is parsed inside the subcommand; CLI11 reports it the same way.
  try {
    if (submit_verb->parsed()) return submit(v, out, err);
    if (status_verb->parsed()) return status(v, out);
    if (jobs_verb->parsed()) return jobs(v, out, err);
    if (watch_verb->parsed()) return watch(v, out);
    for (const auto& [verb, name] : analysis_verbs) {
      if (verb->parsed()) return analysis_verb(v, name, out);
    }
    if (plot_verb->parsed()) return plot(v, err);
    if (cancel_verb->parsed()) return cancel(v, out);
    if (slurm_submit->parsed()) {
      v.pilots.server_url = v.global.server;
      v.pilots.token_file = v.global.token_file;
      if (!v.dry_run) make_api(v.global).get("/v1/sweeps/" + checked_id(v.pilots.sweep_id));  // it exists
      return submit_pilots(v.pilots, v.dry_run, out);
    }
    if (slurm_status->parsed()) {
      pilot_status(checked_id(v.id), v.pilots.work_dir, out);
      return status(v, out);
    }
    if (slurm_cancel->parsed()) return cancel_pilots(checked_id(v.id), out);
    if (model_verb->parsed()) return model(v, out);
    if (continuum_verb->parsed()) return continuum(v, out);
    err << "jamflow: no verb given (see jamflow --help)\n";
    return k_exit_usage;
  } catch (const CliError& error) {
    err << "jamflow: " << one_line(error.what()) << "\n";
    return error.code();
  } catch (const std::exception& error) {
    err << "jamflow: unexpected error: " << one_line(error.what()) << "\n";
    return k_exit_failed;
  } catch (...) {
    err << "jamflow: unexpected error\n";
    return k_exit_failed;
  }
}

int run(int argc, char** argv) { return run(argc, argv, std::cout, std::cerr); }

}  // namespace jamflow::client
