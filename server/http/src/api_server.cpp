// The HTTP API's server: the store, the search driver and the listener it owns, and the checks
// every request passes before its handler (route, method, auth, body cap, the store's file).
// The handlers are in one file per resource (routes.hpp).
#include "jamflow/http/server.hpp"

#include <httplib.h>

#include <charconv>
#include <filesystem>
#include <string>

#include "api_context.hpp"
#include "api_replies.hpp"
#include "dashboard.hpp"
#include "guarded_listener.hpp"
#include "jamflow/common/exclusive_lock.hpp"
#include "jamflow/common/file_identity.hpp"
#include "jamflow/search/search_driver.hpp"
#include "lease_api.hpp"
#include "request_guard.hpp"
#include "route_table.hpp"
#include "routes.hpp"

namespace jamflow::http {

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
  ApiContext context{options, store, driver, db_identity, startup_check};

  explicit Impl(ServerOptions opts)
      : options(std::move(opts)),
        server_lock(options.db_path + ".server-lock", "the job store " + options.db_path,
                    "another jamflow-server serves it; stop that one, or give this one another --db"),
        store(store::JobStore::open(options.db_path, 10000, options.read_connections)),
        driver(store, options.search_poll), db_identity(options.db_path),
        startup_check(store.quick_check()), guard{options.allowed_hosts, options.allowed_origins, options.token},
        server(listener_limits(options)), leases(store, {options.data_dir, options.bind, options.token}) {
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
                       "method " + req.method + " is not allowed on " + req.path + " (allowed: " + route->allow() +
                           ")");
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
                             std::to_string(options.max_body_bytes) +
                             " bytes); chunked bodies are taken only by "
                             "POST /v1/sweeps and POST /v1/continuum");
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (is_mutating(req.method)) {
      if (auto changed = db_identity.changed()) {
        // Writing on would land in a file nobody reads again (deleted) or not in the one at the path.
        write_error_body(res, 503, std::nullopt,
                         *changed + "; nothing was written: restart the server on the right file");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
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
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, const std::exception_ptr& error) {
      write_error(res, error);
    });
    // Responses httplib makes itself (a body over the cap with Content-Length, a bad request
    // line) get the same JSON shape.
    server.set_error_handler([this](const httplib::Request&, httplib::Response& res) {
      if (!res.body.empty()) return;
      if (res.status == 413) {
        write_error_body(res, 413, std::nullopt,
                         "the request body exceeds " + std::to_string(options.max_body_bytes) + " bytes");
      } else {
        write_error_body(res, res.status, std::nullopt, "request refused with status " + std::to_string(res.status));
      }
    });

    install_sweep_routes(routes, context);
    install_analysis_routes(routes, context);
    install_job_routes(routes, context);
    install_health_routes(routes, context);
    leases.install(routes);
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
