// The routes of the HTTP API, the auth and method checks, the body cap, and the one place that
// turns exceptions into JSON error bodies.
#include "jamflow/http/server.hpp"

#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sys/statvfs.h>
#include <set>
#include <vector>

#include <nlohmann/json.hpp>

#include "continuum_view.hpp"
#include "dashboard.hpp"
#include "jamflow/search/search_driver.hpp"
#include "guarded_listener.hpp"
#include "route_table.hpp"
#include "jamflow/common/exclusive_lock.hpp"
#include "jamflow/common/file_identity.hpp"
#include "jamflow/http/request_error.hpp"
#include "jamflow/sweep/invalid_request.hpp"
#include "jamflow/sweep/sweep_request.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "lease_api.hpp"
#include "query_number.hpp"
#include "request_guard.hpp"
#include "views.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;

constexpr int k_max_json_depth = 64;
constexpr int k_queue_full_retry_after_s = 60;  // Retry-After of a 429 for a full queue
constexpr double k_min_free_bytes = 8.0 * 1024 * 1024;  // below this /healthz calls the disk full

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void write_json(httplib::Response& res, int status, const json& body) {
  res.status = status;
  // Replace rather than throw on bytes that are not UTF-8 (a path echoed in a message).
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void write_error_body(httplib::Response& res, int status, const std::optional<std::string>& field,
                      const std::string& message) {
  res.headers.erase("Content-Length");
  write_json(res, status, {{"error", message}, {"field", field ? json(*field) : json(nullptr)}});
}

// The one exception handler: every error a handler raises becomes a status and a JSON body.
void write_error(httplib::Response& res, const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const RequestError& e) {
    write_error_body(res, e.status(), e.field(), e.what());
  } catch (const sweep::InvalidRequest& e) {
    write_error_body(res, 400, e.field(), e.what());
  } catch (const SceneError& e) {
    write_error_body(res, 400, e.field(), e.what());
  } catch (const store::QueueFull& e) {
    res.set_header("Retry-After", std::to_string(k_queue_full_retry_after_s));
    write_error_body(res, 429, std::nullopt, e.what());
  } catch (const store::StoreError& e) {
    // SQLITE_FULL's message: an environment fault, not a bug (507 Insufficient Storage).
    const bool full = std::string_view(e.what()).find("database or disk is full") != std::string_view::npos;
    if (full) {
      write_error_body(res, 507, std::nullopt,
                       std::string("the disk holding the database is full; free space and retry: ") + e.what());
      return;
    }
    write_error_body(res, e.busy() ? 503 : 500, std::nullopt,
                     e.busy() ? std::string("the database is busy, retry: ") + e.what()
                              : std::string("store error: ") + e.what());
  } catch (const std::invalid_argument& e) {
    write_error_body(res, 400, std::nullopt, e.what());
  } catch (const std::exception& e) {
    write_error_body(res, 500, std::nullopt, std::string("internal error: ") + e.what());
  } catch (...) {
    write_error_body(res, 500, std::nullopt, "internal error of an unknown kind");
  }
}

template <class Handler>
auto guarded(Handler handler) {
  return [handler](const httplib::Request& req, httplib::Response& res) {
    try {
      handler(req, res);
    } catch (...) {
      write_error(res, std::current_exception());
    }
  };
}

// Nesting depth of a JSON text, counted outside strings; guards the parser and the destructor
// against deeply nested input.
int json_depth(const std::string& text) {
  int depth = 0, max_depth = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') max_depth = std::max(max_depth, ++depth);
    else if (c == ']' || c == '}') --depth;
  }
  return max_depth;
}

std::int64_t parse_id(const std::string& text, const std::string& field = "id") {
  std::int64_t id = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || ptr != text.data() + text.size() || id < 1) {
    throw RequestError(404, field, "no such id: " + text);
  }
  return id;
}

// ?key=true|false|1|0; absent is false. Anything else is a 400 naming the allowed spellings.
bool query_flag(const httplib::Request& req, const std::string& key) {
  if (!req.has_param(key.c_str())) return false;
  const std::string text = req.get_param_value(key.c_str());
  if (text == "true" || text == "1") return true;
  if (text == "false" || text == "0") return false;
  throw RequestError(400, key, key + " must be true, false, 1 or 0; got '" + text + "'");
}

// ?source=static|arrested, given at most once; absent is static (pressure_source.hpp).
sweep::PressureSource query_pressure_source(const httplib::Request& req) {
  if (!req.has_param("source")) return sweep::PressureSource::static_relaxed;
  const std::string text = req.get_param_value("source");
  const auto source = sweep::parse_pressure_source(text);
  if (req.get_param_value_count("source") > 1 || !source) {
    throw RequestError(400, "source", std::string("source must be one of ") + sweep::k_pressure_source_values +
                                          " (given once); got '" + text + "'");
  }
  return *source;
}

// ?state=queued,failed (or state=queued&state=failed): the states to list; empty for all.
// Unknown or empty names, in any of the values, are a 400 that names the allowed ones.
std::vector<store::JobState> query_states(const httplib::Request& req) {
  std::vector<store::JobState> states;
  const std::string allowed = "queued, running, done, failed, cancelled";
  const std::size_t values = req.get_param_value_count("state");
  for (std::size_t v = 0; v < values; ++v) {
    const std::string text = req.get_param_value("state", v);
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = text.find(',', start);
      const std::string name = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      const auto state = store::parse_job_state(name);
      if (!state) {
        throw RequestError(400, "state", "state must be a comma-separated list of " + allowed + "; got '" + name + "'");
      }
      if (std::find(states.begin(), states.end(), *state) == states.end()) states.push_back(*state);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return states;
}

}  // namespace

struct ApiServer::Impl {
  ServerOptions options;
  // One server per store: two would each drive every fc_search (and count each other's workers
  // as free, so a search's P-section doubled), and each would answer leases for the same jobs.
  // Taken before the store opens; dropped by the kernel when this process dies.
  common::ExclusiveLock server_lock;
  store::JobStore store;
  search::FcSearchDriver driver;
  common::FileIdentity db_identity;  // the file opened at start-up, compared in /healthz and before writes
  std::string startup_check;         // PRAGMA quick_check at start-up: "ok" or the defects
  GuardPolicy guard;
  GuardedServer server;
  RouteTable routes{server};  // after server: registers on it
  LeaseApi leases;

  explicit Impl(ServerOptions opts)
      : options(std::move(opts)),
        server_lock(options.db_path + ".server-lock", "the job store " + options.db_path,
                    "another jamflow-server serves it; stop that one, or give this one another --db"),
        store(store::JobStore::open(options.db_path, 10000, options.read_connections)),
        driver(store, options.search_poll), db_identity(options.db_path), startup_check(store.quick_check()),
        guard{options.allowed_hosts, options.allowed_origins, options.token}, server(listener_limits(options)),
        leases(store, {options.data_dir, options.bind, options.token}) {
    install();
  }

  static ListenerLimits listener_limits(const ServerOptions& options) {
    ListenerLimits limits;
    limits.request_deadline = options.request_deadline;
    limits.request_threads = options.threads;
    limits.reserved_threads = options.reserved_threads;
    limits.max_connections = options.max_connections;
    // Health checks and the workers' lease calls must answer while every other thread is busy.
    limits.is_reserved_path = [](std::string_view path) {
      return path == "/healthz" || path.rfind("/v1/leases", 0) == 0;
    };
    // State uploads (up to 64 MiB each) have threads of their own, so that two slow ones cannot
    // hold the reserved threads.
    limits.is_upload = [](std::string_view method, std::string_view path) {
      return method == "PUT" && is_lease_state_path(path);
    };
    return limits;
  }

  // Method, path and auth checks, before any body is read.
  httplib::Server::HandlerResponse pre_route(const httplib::Request& req, httplib::Response& res) {
    const RouteTable::Route* route = routes.find(req.path);
    if (!route) {
      write_error_body(res, 404, std::nullopt, "no such endpoint: " + req.path + " (see docs/api.md)");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!route->allows(req.method)) {
      res.set_header("Allow", route->allow());
      write_error_body(res, 405, std::nullopt,
                       "method " + req.method + " is not allowed on " + req.path + " (allowed: " + route->allow() + ")");
      return httplib::Server::HandlerResponse::Handled;
    }
    GuardedRequest view;
    view.method = req.method;
    const auto header = [&req](const char* name) -> std::optional<std::string> {
      if (!req.has_header(name)) return std::nullopt;
      return req.get_header_value(name);
    };
    view.host = header("Host");
    view.origin = header("Origin");
    view.content_type = header("Content-Type");
    view.authorization = header("Authorization");
    view.local_addr = req.local_addr;
    const std::string length = req.get_header_value("Content-Length");
    view.has_body = req.has_header("Transfer-Encoding") ||
                    (!length.empty() && length.find_first_not_of("0 \t") != std::string::npos);
    // Lease state uploads are bytes checked by content hash (lease_api.hpp), not JSON.
    const bool state_upload = is_lease_state_upload(req.method, req.path, req.get_header_value("Content-Type"));
    if (state_upload) view.has_body = false;
    if (const auto refusal = check_request(view, guard)) {
      if (refusal->status == 401) res.set_header("WWW-Authenticate", "Bearer");
      write_error_body(res, refusal->status, refusal->field, refusal->message);
      return httplib::Server::HandlerResponse::Handled;
    }
    // cpp-httplib's one cap is the lease API's state size (it serves the uploads); every other
    // route keeps the general cap, checked here before a byte of the body is read. The two
    // routes that count their body as it arrives (read_capped_body) read and drop up to 4 times
    // the cap so that the client reads its 413 rather than a reset; only they take a chunked
    // body, which has no length to check.
    const bool counts_its_body = req.method == "POST" && (req.path == "/v1/sweeps" || req.path == "/v1/continuum");
    if (!state_upload && view.has_body) {
      std::size_t declared = 0;
      const auto [end, ec] = std::from_chars(length.data(), length.data() + length.size(), declared);
      const std::size_t refused_above = counts_its_body ? 4 * options.max_body_bytes : options.max_body_bytes;
      if (ec == std::errc() && end == length.data() + length.size() && declared > refused_above) {
        write_error_body(res, 413, std::nullopt,
                         "the request body exceeds " + std::to_string(options.max_body_bytes) + " bytes");
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.has_header("Transfer-Encoding") && !counts_its_body) {
        write_error_body(res, 411, "Content-Length",
                         "a body sent to " + req.path + " needs a Content-Length (at most " +
                             std::to_string(options.max_body_bytes) + " bytes); chunked bodies are taken only by "
                             "POST /v1/sweeps and POST /v1/continuum");
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (is_mutating(req.method)) {
      if (auto changed = db_identity.changed()) {
        // Writing on would land in a file nobody reads again (deleted) or not in the one at the path.
        write_error_body(res, 503, std::nullopt, *changed + "; nothing was written: restart the server on the right file");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  // What makes the store unfit to serve: the file replaced or deleted, a failed start-up check,
  // a disk with (nearly) no room left.
  std::vector<std::string> store_problems() const {
    std::vector<std::string> problems;
    if (auto changed = db_identity.changed()) problems.push_back(*changed + "; restart the server on the right file");
    if (startup_check != "ok") {
      problems.push_back("PRAGMA quick_check of '" + options.db_path + "' at start-up found: " + startup_check);
    }
    const std::filesystem::path folder = std::filesystem::absolute(options.db_path).parent_path();
    struct statvfs disk {};
    if (::statvfs(folder.c_str(), &disk) == 0) {
      const double free_bytes = static_cast<double>(disk.f_bavail) * static_cast<double>(disk.f_frsize);
      if (free_bytes < k_min_free_bytes) {
        problems.push_back("the disk holding '" + options.db_path + "' has " +
                           std::to_string(static_cast<long long>(free_bytes)) + " bytes free (below " +
                           std::to_string(static_cast<long long>(k_min_free_bytes)) + ")");
      }
    }
    return problems;
  }

  sweep::SweepGroup group_or_404(const std::string& id_text, const std::string& field = "id") {
    const std::int64_t id = parse_id(id_text, field);
    auto group = sweep::load_group(store, id);
    if (!group) throw RequestError(404, field, "no sweep with id " + std::to_string(id));
    return std::move(*group);
  }

  // The body, counted as it arrives (cpp-httplib 0.11 does not cap chunked bodies itself): past
  // max_body_bytes nothing more is kept; up to 4 times the cap is still read and dropped, so a
  // client that sends a little too much reads its 413 instead of a reset; beyond that the
  // connection is cut. Every JSON route reads its body through here.
  std::string read_capped_body(httplib::Response& res, const httplib::ContentReader& reader) const {
    std::string body;
    std::size_t received = 0;
    bool too_big = false;
    const bool read = reader([&](const char* data, std::size_t length) {
      received += length;
      if (received > options.max_body_bytes) {
        too_big = true;
        body.clear();
        return received <= 4 * options.max_body_bytes;
      }
      body.append(data, length);
      return true;
    });
    if (too_big || res.status == 413) {
      throw RequestError(413, std::nullopt,
                         "the request body exceeds " + std::to_string(options.max_body_bytes) + " bytes");
    }
    if (!read) throw RequestError(400, std::nullopt, "the request body could not be read");
    return body;
  }

  void submit(const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
    const std::string body = read_capped_body(res, reader);
    if (json_depth(body) > k_max_json_depth) {
      throw RequestError(400, std::nullopt, "the request nests deeper than " + std::to_string(k_max_json_depth) + " levels");
    }
    json doc;
    try {
      doc = json::parse(body);
    } catch (const json::exception& e) {  // syntax errors, and numbers beyond double range
      throw RequestError(400, std::nullopt, std::string("malformed JSON: ") + e.what());
    }
    const sweep::SweepPlan plan = sweep::parse_sweep_request(doc, options.max_jobs_per_sweep);
    store::SweepSubmission submission;
    submission.name = plan.name;
    submission.request_json = doc.dump();
    submission.priority = plan.priority;
    submission.max_attempts = plan.max_attempts;
    submission.scenes = plan.scenes;
    submission.max_queued_jobs = options.max_queued_jobs;
    const auto result = store.submit_sweep(submission);
    write_json(res, 201, {{"id", result.sweep_id}, {"jobs", result.jobs}, {"reused", result.reused},
                          {"kind", plan.fc_search ? "fc_search" : "grid"}});
  }

  void install() {
    server.set_payload_max_length(options.max_body_bytes);
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      httplib::Server::HandlerResponse verdict = httplib::Server::HandlerResponse::Handled;
      try {
        verdict = pre_route(req, res);
      } catch (...) {
        write_error(res, std::current_exception());
      }
      // A request refused here leaves its body unread: those bytes are no next request.
      const std::string length = req.get_header_value("Content-Length");
      const bool declares_body = req.has_header("Transfer-Encoding") ||
                                 (!length.empty() && length.find_first_not_of("0 \t") != std::string::npos);
      if (verdict == httplib::Server::HandlerResponse::Handled && declares_body) close_connection_after_response();
      return verdict;
    });
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr error) {
      write_error(res, error);
    });
    // Responses httplib makes itself (a body over the cap with Content-Length, a bad request
    // line) get the same JSON shape.
    server.set_error_handler([this](const httplib::Request&, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413) {
        write_error_body(res, 413, std::nullopt, "the request body exceeds " + std::to_string(options.max_body_bytes) + " bytes");
      } else {
        write_error_body(res, res.status, std::nullopt, "request refused with status " + std::to_string(res.status));
      }
    });

    routes.post("/v1/sweeps", [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
      try {
        submit(req, res, reader);
      } catch (...) {
        write_error(res, std::current_exception());
      }
    });
    routes.get("/v1/sweeps", guarded([this](const httplib::Request&, httplib::Response& res) {
      // Two queries whatever the store holds (the dashboard polls this every 3 s).
      json sweeps = json::array();
      const double now = now_seconds();
      const auto steps = store.computed_particle_steps_of_every_sweep();
      for (const auto& group : sweep::sweep_groups(store.list_sweeps())) {
        const auto found = steps.find(group.root.id);
        sweeps.push_back(sweep_json(group, now, found == steps.end() ? 0 : found->second));
      }
      write_json(res, 200, {{"sweeps", sweeps}});
    }));
    routes.get(R"(/v1/sweeps/([^/]+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const sweep::SweepGroup group = group_or_404(req.matches[1]);
      write_json(res, 200, sweep_json(group, now_seconds(), store.computed_particle_steps(group.root.id)));
    }));
    routes.del(R"(/v1/sweeps/([^/]+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const sweep::SweepGroup group = group_or_404(req.matches[1]);
      store::CancelResult total;
      // Children first, so that jobs they share with the parent are cancelled, not kept.
      std::vector<std::int64_t> order;
      for (const auto& child : group.children) order.push_back(child.id);
      order.push_back(group.root.id);
      driver.exclusive([&] {
        for (std::int64_t id : order) {
          if (auto r = store.cancel_sweep(id)) {
            total.cancelled += r->cancelled;
            total.stopping += r->stopping;
            if (id == group.root.id) total.kept += r->kept;
          }
        }
      });
      write_json(res, 200, {{"id", group.root.id}, {"cancelled", total.cancelled}, {"stopping", total.stopping},
                            {"kept", total.kept}});
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/flux)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      write_json(res, 200, flux_json(group.root.id, sweep::load_points(store, group)));
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/fc)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      const auto points = sweep::load_points(store, group);
      json search = nullptr;
      if (auto request = sweep::stored_fc_search(group.request)) {
        search = search::search_report(*request, points, group.root.cancelled_at.has_value());
      }
      write_json(res, 200, fc_json(group.root.id, points, std::move(search)));
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/pressure)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      const auto fit_min = query_number(req, "fit_min", 0.0, 1.0);
      const auto fit_max = query_number(req, "fit_max", 0.0, 1.0);
      const sweep::PressureSource source = query_pressure_source(req);
      write_json(res, 200, pressure_json(group.root.id, sweep::load_points(store, group), source, fit_min, fit_max));
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/collapse)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      PhiCSource phi_c;
      phi_c.query = query_number(req, "phi_c", 0.0, SceneLimits::phi0_max);
      phi_c.per_H = query_flag(req, "phi_c_per_H");
      phi_c.source = query_pressure_source(req);
      const double eps_max = query_number(req, "eps_max", 0.0, 100.0).value_or(1.0);
      std::vector<sweep::JobPoint> pressure;
      if (req.has_param("pressure_sweep")) {
        const auto pressure_group = group_or_404(req.get_param_value("pressure_sweep"), "pressure_sweep");
        pressure = sweep::load_points(store, pressure_group);
        phi_c.pressure_points = &pressure;
        phi_c.pressure_sweep = pressure_group.root.id;
      }
      auto points = sweep::load_points(store, group);
      json with = json::array();
      if (req.has_param("with")) {
        // ?with=ID[,ID...]: other sweeps' points join the tables (e.g. Q(f) grids of several H
        // beside an f_c search); a job shared by two sweeps counts once.
        std::set<std::int64_t> seen;
        for (const auto& p : points) seen.insert(p.id);
        const std::string text = req.get_param_value("with");
        std::size_t start = 0;
        while (true) {
          const std::size_t comma = text.find(',', start);
          const auto other = group_or_404(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start), "with");
          with.push_back(other.root.id);
          for (auto& p : sweep::load_points(store, other)) {
            if (seen.insert(p.id).second) points.push_back(std::move(p));
          }
          if (comma == std::string::npos) break;
          start = comma + 1;
        }
      }
      auto answer = collapse_json(group.root.id, points, phi_c, eps_max);
      answer["with"] = std::move(with);
      write_json(res, 200, answer);
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/jobs)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      const auto states = query_states(req);
      write_json(res, 200, sweep_jobs_json(group.root.id, store.list_sweep_jobs(group.root.id, states)));
    }));
    routes.get(R"(/v1/sweeps/([^/]+)/continuum)", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const auto group = group_or_404(req.matches[1]);
      write_json(res, 200, continuum_sweep_json(group.root.id, group_jobs(store, group), continuum_query(req)));
    }));
    routes.post("/v1/continuum", [this](const httplib::Request&, httplib::Response& res,
                                         const httplib::ContentReader& reader) {
      try {
        write_json(res, 200, continuum_model_json(parse_continuum_body(read_capped_body(res, reader))));
      } catch (...) {
        write_error(res, std::current_exception());
      }
    });
    routes.get(R"(/v1/jobs/([^/]+))", guarded([this](const httplib::Request& req, httplib::Response& res) {
      const std::int64_t id = parse_id(req.matches[1]);
      const auto detail = store.get_job(id);
      if (!detail) throw RequestError(404, "id", "no job with id " + std::to_string(id));
      write_json(res, 200, job_json(*detail));
    }));
    routes.get("/healthz", guarded([this](const httplib::Request&, httplib::Response& res) {
      std::vector<std::string> problems = store_problems();
      if (problems.empty()) {
        try {
          store.metrics();  // proves the database answers
        } catch (const store::StoreError& e) {
          problems.push_back(std::string("the database does not answer: ") + e.what());
        }
      }
      json body{{"status", problems.empty() ? "ok" : "unhealthy"}, {"schema_version", store::JobStore::schema_version()},
                {"data_dir", options.data_dir}};
      if (!problems.empty()) body["problems"] = problems;
      write_json(res, problems.empty() ? 200 : 503, body);
    }));
    leases.install(routes);
    routes.get("/metrics", guarded([this](const httplib::Request&, httplib::Response& res) {
      res.set_content(metrics_text(store), "text/plain; version=0.0.4");
    }));
    install_dashboard(routes);
  }
};

ApiServer::ApiServer(ServerOptions options) {
  if (!options.data_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.data_dir, ec);
    if (ec) throw std::runtime_error("cannot create the data folder " + options.data_dir + ": " + ec.message());
  }
  m_impl = std::make_unique<Impl>(std::move(options));
}

ApiServer::~ApiServer() {
  stop();
  m_impl->driver.stop();
}

int ApiServer::bind_to_any_port() { return m_impl->server.bind_to_any_port(m_impl->options.bind); }
bool ApiServer::bind_to_port() { return m_impl->server.bind_to_port(m_impl->options.bind, m_impl->options.port); }
bool ApiServer::listen_after_bind() {
  m_impl->server.widen_accept_backlog();
  return m_impl->server.listen_after_bind();
}
void ApiServer::stop() { m_impl->server.stop(); }
bool ApiServer::is_running() const { return m_impl->server.is_running(); }
std::optional<BoundAddress> ApiServer::bound_address() const { return m_impl->server.bound_address(); }
std::int64_t ApiServer::search_pass() { return m_impl->driver.pass(); }
store::JobStore& ApiServer::job_store() { return m_impl->store; }

}  // namespace jamflow::http
