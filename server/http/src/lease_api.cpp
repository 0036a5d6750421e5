// The /v1/leases/... routes (see lease_api.hpp and docs/api.md).
#include "lease_api.hpp"

#include <httplib.h>

#include <charconv>
#include <chrono>
#include <filesystem>
#include <regex>

#include <nlohmann/json.hpp>

#include "guarded_listener.hpp"
#include "jamflow/common/file_io.hpp"
#include "jamflow/hash.hpp"
#include "jamflow/http/request_error.hpp"
#include "jamflow/http/server.hpp"
#include "jamflow/store/job_store.hpp"
#include "request_guard.hpp"
#include "result_check.hpp"
#include "route_table.hpp"
#include "state_upload.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;

constexpr const char* k_content_hash_header = "X-Content-Hash";
constexpr double k_lease_seconds_max = 86400.0;

std::string content_hash(std::string_view bytes) { return hash128_hex(bytes); }

void reply(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

std::int64_t path_id(const std::string& text, const char* field) {
  std::int64_t id = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || ptr != text.data() + text.size() || id < 1) {
    throw RequestError(404, field, std::string(field) + " must be a positive integer, got '" + text + "'");
  }
  return id;
}

// A family hash names files: 32 lowercase hex digits and nothing else.
std::string family_of(const std::string& text) {
  const bool ok = text.size() == 32 && text.find_first_not_of("0123456789abcdef") == std::string::npos;
  if (!ok) throw RequestError(404, "family", "family must be 32 lowercase hex digits, got '" + text + "'");
  return text;
}

json body_of(const httplib::Request& req) {
  if (req.body.size() > (1U << 20)) throw RequestError(413, std::nullopt, "a lease request body is at most 1 MiB");
  try {
    json doc = json::parse(req.body);
    if (!doc.is_object()) throw RequestError(400, std::nullopt, "the body must be a JSON object");
    return doc;
  } catch (const json::exception& e) {
    throw RequestError(400, std::nullopt, std::string("malformed JSON: ") + e.what());
  }
}

std::string text_field(const json& doc, const char* name) {
  if (!doc.contains(name) || !doc[name].is_string()) {
    throw RequestError(400, name, std::string(name) + " must be a string");
  }
  return doc[name].get<std::string>();
}

std::int64_t id_field(const json& doc, const char* name) {
  if (!doc.contains(name) || !doc[name].is_number_integer() || doc[name].get<std::int64_t>() < 1) {
    throw RequestError(400, name, std::string(name) + " must be a positive integer");
  }
  return doc[name].get<std::int64_t>();
}

double seconds_field(const json& doc, const char* name) {
  if (!doc.contains(name) || !doc[name].is_number()) {
    throw RequestError(400, name, std::string(name) + " must be a number in (0, 86400]");
  }
  const double x = doc[name].get<double>();
  if (!(x > 0.0) || x > k_lease_seconds_max) {
    throw RequestError(400, name, std::string(name) + " must be a number in (0, 86400], got " + std::to_string(x));
  }
  return x;
}

// The fenced write's answer: 200 applied, 409 when the token no longer holds the job.
void reply_write(httplib::Response& res, store::WriteOutcome outcome) {
  if (outcome == store::WriteOutcome::applied) {
    reply(res, 200, {{"verdict", "applied"}});
  } else {
    reply(res, 409,
          {{"verdict", "lease_lost"},
           {"error", "the lease token no longer holds this job (expired and taken over, or finished)"},
           {"field", "token"}});
  }
}

class LeaseRoutes {
 public:
  LeaseRoutes(store::JobStore& store, LeaseApiOptions options) : m_store(store), m_options(std::move(options)) {}

  void install(RouteTable& routes) {
    // Checkpoints and prepared states are bigger than the API's other bodies; every other body
    // route caps its own body as it reads it.
    routes.server().set_payload_max_length(m_options.max_state_bytes);
    routes.post("/v1/leases/workers", wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const std::int64_t pid = doc.value("pid", std::int64_t{0});
                  reply(res, 201, {{"worker_id", m_store.register_worker(text_field(doc, "host"), pid)}});
                }));
    routes.post(R"(/v1/leases/workers/([^/]+)/(alive|stopped))",
                wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const std::int64_t id = path_id(req.matches[1], "worker_id");
                  if (req.matches[2] == "alive")
                    m_store.worker_heartbeat(id);
                  else
                    m_store.worker_stopped(id);
                  reply(res, 200, {{"worker_id", id}});
                }));
    routes.get("/v1/leases/backlog", wrap([this](const httplib::Request&, httplib::Response& res) {
                 const store::Metrics metrics = m_store.metrics();
                 reply(res, 200, {{"queued", metrics.jobs.queued}, {"running", metrics.jobs.running}});
               }));
    routes.post("/v1/leases/claim", wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const auto lease = m_store.claim(worker_field(doc), seconds_field(doc, "lease_seconds"));
                  if (!lease) {
                    reply(res, 200, {{"lease", nullptr}});
                    return;
                  }
                  reply(res, 200,
                        {{"lease",
                          {{"job_id", lease->job_id},
                           {"token", lease->token},
                           {"expires_at", lease->expires_at},
                           {"hash", lease->hash},
                           {"family_hash", lease->family_hash},
                           {"scene", json::parse(lease->scene_json)},
                           {"attempt", lease->attempt},
                           {"max_attempts", lease->max_attempts}}}});
                }));
    routes.post(R"(/v1/leases/([^/]+)/heartbeat)", wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const std::int64_t job = path_id(req.matches[1], "job_id");
                  const json progress = doc.contains("progress") ? doc["progress"] : json::object();
                  switch (m_store.heartbeat(job, text_field(doc, "token"), progress.dump(),
                                            seconds_field(doc, "lease_seconds"))) {
                    case store::HeartbeatVerdict::proceed: reply(res, 200, {{"verdict", "proceed"}}); return;
                    case store::HeartbeatVerdict::cancelled: reply(res, 200, {{"verdict", "cancelled"}}); return;
                    case store::HeartbeatVerdict::lease_lost: reply_write(res, store::WriteOutcome::lease_lost); return;
                  }
                }));
    routes.post(R"(/v1/leases/([^/]+)/complete)", wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  if (!doc.contains("result") || !doc["result"].is_object()) {
                    throw RequestError(400, "result", "result must be the run's result JSON object");
                  }
                  // What is stored is read by the dashboard and the analysis as the schema says.
                  if (const auto violation = check_result(doc["result"])) {
                    throw RequestError(422, violation->field, violation->message + " (schema/result.schema.json)");
                  }
                  reply_write(res, m_store.complete(path_id(req.matches[1], "job_id"), text_field(doc, "token"),
                                                    doc["result"].dump()));
                }));
    routes.post(R"(/v1/leases/([^/]+)/fail)", wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  if (!doc.contains("retryable") || !doc["retryable"].is_boolean()) {
                    throw RequestError(400, "retryable", "retryable must be true or false");
                  }
                  reply_write(res, m_store.fail(path_id(req.matches[1], "job_id"), text_field(doc, "token"),
                                                text_field(doc, "error"), doc["retryable"].get<bool>()));
                }));
    routes.post(R"(/v1/leases/([^/]+)/(release|note))",
                wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const std::int64_t job = path_id(req.matches[1], "job_id");
                  const std::string token = text_field(doc, "token"), reason = text_field(doc, "reason");
                  reply_write(res, req.matches[2] == "release" ? m_store.release(job, token, reason)
                                                               : m_store.note(job, token, reason));
                }));
    // A job's checkpoint, fenced on its lease token (?token=).
    routes.get(R"(/v1/leases/([^/]+)/checkpoint)", wrap([this](const httplib::Request& req, httplib::Response& res) {
                 send_file(res, checkpoint_path(held(req)));
               }));
    routes.put(
        R"(/v1/leases/([^/]+)/checkpoint)",
        wrap_upload([this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
          const std::string path = checkpoint_path(held(req));  // before a byte of the body
          ReceivedState state = receive_state(req, reader, path, m_options.max_state_bytes);
          held(req);  // the lease may have been lost while the body arrived
          state.install();
          reply_stored(res, state);
        }));
    routes.del(R"(/v1/leases/([^/]+)/checkpoint)", wrap([this](const httplib::Request& req, httplib::Response& res) {
                 std::error_code ignored;
                 std::filesystem::remove(checkpoint_path(held(req)), ignored);
                 reply(res, 200, {{"removed", true}});
               }));
    // A family's preparation: the lock, the prepared state (fenced on a job of the family).
    routes.post(R"(/v1/leases/families/([^/]+)/claim)",
                wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const store::Lease lease =
                      held_job(id_field(doc, "job_id"), text_field(doc, "token"), family_of(req.matches[1]));
                  const auto turn = m_store.claim_preparation(lease.family_hash, lease.scene_json, worker_field(doc),
                                                              seconds_field(doc, "lock_seconds"));
                  const char* name = turn == store::PreparationClaim::ready   ? "ready"
                                     : turn == store::PreparationClaim::yours ? "yours"
                                                                              : "busy";
                  reply(res, 200, {{"turn", name}});
                }));
    routes.post(R"(/v1/leases/families/([^/]+)/(abandon|forget))",
                wrap([this](const httplib::Request& req, httplib::Response& res) {
                  const json doc = body_of(req);
                  const std::string family = family_of(req.matches[1]);
                  if (req.matches[2] == "abandon") {
                    m_store.abandon_preparation(family, id_field(doc, "worker_id"));
                  } else {
                    // Only a lease holder of the family's jobs (who found the state damaged) may.
                    held_job(id_field(doc, "job_id"), text_field(doc, "token"), family);
                    m_store.forget_prepared(family);
                    std::error_code ignored;
                    std::filesystem::remove(prepared_path(family), ignored);
                  }
                  reply(res, 200, {{"family_hash", family}});
                }));
    routes.get(R"(/v1/leases/families/([^/]+)/prepared)",
               wrap([this](const httplib::Request& req, httplib::Response& res) {
                 const std::string family = family_of(req.matches[1]);
                 const auto info = m_store.get_family(family);
                 if (!info || info->prepared_path.empty()) {
                   throw RequestError(404, "family", "family " + family + " has no prepared state yet");
                 }
                 send_file(res, info->prepared_path);
               }));
    // Fenced on the family's lock: only the worker that holds it (claim answered yours) may
    // publish, and only while nothing is published.
    routes.put(
        R"(/v1/leases/families/([^/]+)/prepared)",
        wrap_upload([this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
          const std::string family = family_of(req.matches[1]);
          held_job(query_id(req, "job_id"), query_text(req, "token"), family);
          const std::int64_t worker_id = query_id(req, "worker_id");
          const std::int64_t particle_steps = query_id(req, "particle_steps");
          lock_holder(family, worker_id);  // before a byte of the body
          const std::string path = prepared_path(family);
          ReceivedState state = receive_state(req, reader, path, m_options.max_state_bytes);
          if (!m_store.finish_preparation(family, worker_id, path, particle_steps)) {
            lock_holder(family, worker_id);  // names what changed while the body arrived
            throw RequestError(409, "worker_id",
                               "the preparation lock of family " + family + " was lost while the state arrived");
          }
          try {
            state.install();
          } catch (...) {
            m_store.forget_prepared(family);  // recorded, but not in place: the next asker prepares
            throw;
          }
          reply_stored(res, state);
        }));
  }

 private:
  // Authentication, then the handler; errors go to the server's exception handler.
  template <class Handler> httplib::Server::Handler wrap(Handler handler) {
    return [this, handler](const httplib::Request& req, httplib::Response& res) {
      authenticate(req);
      handler(req, res);
    };
  }

  // The same for a state upload, whose handler reads the body itself (state_upload.hpp). A
  // refused upload's connection is closed: what is left of its body is no next request.
  template <class Handler> httplib::Server::HandlerWithContentReader wrap_upload(Handler handler) {
    return [this, handler](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
      try {
        authenticate(req);
        handler(req, res, reader);
      } catch (...) {
        close_connection_after_response();
        throw;
      }
    };
  }

  static void reply_stored(httplib::Response& res, const ReceivedState& state) {
    reply(res, 200, {{"content_hash", state.content_hash()}, {"bytes", state.bytes()}});
  }

  // The worker_id of a claim: a registered worker (the jobs' owner column names one).
  std::int64_t worker_field(const json& doc) {
    const std::int64_t id = id_field(doc, "worker_id");
    if (!m_store.has_worker(id)) {
      throw RequestError(404, "worker_id",
                         "worker_id " + std::to_string(id) +
                             " is not a registered worker; register with "
                             "POST /v1/leases/workers and use the worker_id it answers");
    }
    return id;
  }

  // 409 unless worker_id holds the family's preparation lock and nothing is published yet.
  void lock_holder(const std::string& family, std::int64_t worker_id) {
    const auto info = m_store.get_family(family);
    if (info && !info->prepared_path.empty()) {
      throw RequestError(409, "family",
                         "family " + family +
                             " has a published prepared state already; it is "
                             "replaced only after POST .../forget");
    }
    const bool holds = info && info->preparing_worker == std::to_string(worker_id) && info->preparing_until &&
                       *info->preparing_until > now_seconds();
    if (!holds) {
      throw RequestError(409, "worker_id",
                         "worker " + std::to_string(worker_id) +
                             " does not hold the preparation "
                             "lock of family " +
                             family + " (claim answered busy, or the lock expired)");
    }
  }

  static double now_seconds() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  }

  void authenticate(const httplib::Request& req) const {
    if (!m_options.token) {
      if (!is_loopback_address(m_options.bind)) {
        throw RequestError(403, std::nullopt,
                           "the lease API is not served on the non-loopback address " + m_options.bind +
                               " without a token: start jamflow-server with --token-file");
      }
      return;
    }
    if (!bearer_token_matches(req.get_header_value("Authorization"), *m_options.token)) {
      throw RequestError(401, "Authorization", "the lease API needs the header Authorization: Bearer <token>");
    }
  }

  static std::string query_text(const httplib::Request& req, const char* name) {
    if (!req.has_param(name)) throw RequestError(400, name, std::string("the query needs ") + name);
    return req.get_param_value(name);
  }
  static std::int64_t query_id(const httplib::Request& req, const char* name) {
    const std::string text = query_text(req, name);
    std::int64_t id = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
    if (ec != std::errc() || ptr != text.data() + text.size() || id < 0) {
      throw RequestError(400, name, std::string(name) + " must be a non-negative integer, got '" + text + "'");
    }
    return id;
  }

  // The job of /v1/leases/{job}/... when ?token= still holds it; 409 otherwise.
  store::Lease held(const httplib::Request& req) {
    return held_job(path_id(req.matches[1], "job_id"), query_text(req, "token"), std::nullopt);
  }
  store::Lease held_job(std::int64_t job_id, const std::string& token, std::optional<std::string> family) {
    const std::optional<store::Lease> lease = m_store.held_lease(job_id, token);
    if (!lease) throw RequestError(409, "token", "the lease token no longer holds job " + std::to_string(job_id));
    if (family && lease->family_hash != *family) {
      throw RequestError(400, "family", "job " + std::to_string(job_id) + " belongs to family " + lease->family_hash);
    }
    return *lease;
  }

  std::string checkpoint_path(const store::Lease& lease) const {
    return (std::filesystem::path(m_options.data_dir) / (lease.hash + ".ckpt")).string();
  }
  std::string prepared_path(const std::string& family) const {
    return (std::filesystem::path(m_options.data_dir) / ("prepared-" + family + ".ckpt")).string();
  }

  static void send_file(httplib::Response& res, const std::string& path) {
    if (!std::filesystem::exists(path)) throw RequestError(404, std::nullopt, "no such state on the server");
    std::string body = common::read_file(path);
    res.status = 200;
    res.set_header(k_content_hash_header, content_hash(body));
    res.set_content(body, "application/octet-stream");  // httplib 0.11 takes no rvalue
  }

  store::JobStore& m_store;
  LeaseApiOptions m_options;
};

}  // namespace

bool is_lease_state_upload(const std::string& method, const std::string& path, const std::string& content_type) {
  return method == "PUT" && content_type == "application/octet-stream" && is_lease_state_path(path);
}

bool is_lease_state_path(std::string_view path) {
  static const std::regex state(R"(/v1/leases/([^/]+/checkpoint|families/[^/]+/prepared))");
  return std::regex_match(path.begin(), path.end(), state);
}

bool is_loopback_address(const std::string& address) {
  return address == "localhost" || address == "::1" || address.rfind("127.", 0) == 0;
}

struct LeaseApi::Impl {
  LeaseRoutes routes;
};

LeaseApi::LeaseApi(store::JobStore& store, LeaseApiOptions options)
    : m_impl(std::make_unique<Impl>(Impl{LeaseRoutes(store, std::move(options))})) {}
LeaseApi::~LeaseApi() = default;
void LeaseApi::install(RouteTable& routes) { m_impl->routes.install(routes); }

}  // namespace jamflow::http
