// JobQueue over HTTP (see http_queue.hpp). Each request takes an httplib::Client (one
// connection) of its own, so concurrent callers (the run and the heartbeat thread) never share
// a connection; with keep_alive it comes from, and goes back to, a small pool.
#include "http_queue.hpp"

#include <httplib.h>

#include <cstdio>
#include <mutex>
#include <regex>
#include <stdexcept>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/common/token_file.hpp"
#include "jamflow/hash.hpp"

namespace jamflow::worker {

namespace {

using nlohmann::json;

constexpr const char* k_content_hash_header = "X-Content-Hash";

std::string error_text(const httplib::Result& result) {
  try {
    const json body = json::parse(result->body);
    if (body.contains("error") && body["error"].is_string()) return body["error"].get<std::string>();
  } catch (const json::exception&) {
  }
  return result->body.substr(0, 200);
}

// Idle keep-alive connections to one server (see HttpQueueOptions). A request takes the most
// recently used idle connection, or opens one; a request that answered (any status) gives its
// connection back, one that did not (refused, reset, timed out) closes it.
class ConnectionPool {
 public:
  using Clock = std::chrono::steady_clock;

  ConnectionPool(std::string url, HttpQueueOptions options) : m_url(std::move(url)), m_options(options) {}

  template <class Request> httplib::Result send(Request request) {
    std::unique_ptr<httplib::Client> client = take();
    httplib::Result result = request(*client);
    if (result && m_options.keep_alive) give_back(std::move(client));
    return result;
  }

 private:
  struct Idle {
    std::unique_ptr<httplib::Client> client;
    Clock::time_point since;
  };

  std::unique_ptr<httplib::Client> take() {
    if (m_options.keep_alive) {
      std::lock_guard lock(m_mutex);
      if (!m_idle.empty() && Clock::now() - m_idle.back().since <= m_options.reuse_within) {
        std::unique_ptr<httplib::Client> client = std::move(m_idle.back().client);
        m_idle.pop_back();
        return client;
      }
      m_idle.clear();  // all idle longer than reuse_within (the last is the most recent): closed
    }
    auto client = std::make_unique<httplib::Client>(m_url);
    client->set_connection_timeout(5, 0);
    client->set_read_timeout(30, 0);
    client->set_write_timeout(30, 0);
    client->set_keep_alive(m_options.keep_alive);
    return client;
  }

  void give_back(std::unique_ptr<httplib::Client> client) {
    std::lock_guard lock(m_mutex);
    m_idle.push_back({std::move(client), Clock::now()});
  }

  std::string m_url;
  HttpQueueOptions m_options;
  std::mutex m_mutex;
  std::vector<Idle> m_idle;  // the most recently used last
};

class HttpQueue final : public JobQueue {
 public:
  HttpQueue(std::string url, std::string token, HttpQueueOptions options)
      : m_url(url), m_token(std::move(token)), m_connections(std::move(url), options) {}

  std::string describe() const override { return m_url; }

  std::int64_t register_worker(const std::string& host, std::int64_t pid) override {
    return post("/v1/leases/workers", {{"host", host}, {"pid", pid}}).at("worker_id").get<std::int64_t>();
  }
  void worker_alive(std::int64_t worker_id) override {
    post("/v1/leases/workers/" + std::to_string(worker_id) + "/alive", json::object());
  }
  void worker_stopped(std::int64_t worker_id) override {
    post("/v1/leases/workers/" + std::to_string(worker_id) + "/stopped", json::object());
  }
  QueueBacklog backlog() override {
    const json body = parse(checked(request([&](httplib::Client& c) { return c.Get("/v1/leases/backlog", headers()); }),
                                    "GET /v1/leases/backlog"));
    return {body.at("queued").get<std::int64_t>(), body.at("running").get<std::int64_t>()};
  }

  std::optional<JobLease> claim(std::int64_t worker_id, double lease_seconds) override {
    const json body = post("/v1/leases/claim", {{"worker_id", worker_id}, {"lease_seconds", lease_seconds}});
    const json& lease = body.at("lease");
    if (lease.is_null()) return std::nullopt;
    return JobLease{lease.at("job_id").get<std::int64_t>(),
                    lease.at("token").get<std::string>(),
                    lease.at("expires_at").get<double>(),
                    lease.at("hash").get<std::string>(),
                    lease.at("family_hash").get<std::string>(),
                    lease.at("scene").dump(),
                    lease.at("attempt").get<int>(),
                    lease.value("max_attempts", 0)};
  }
  LeaseVerdict heartbeat(const JobLease& lease, const std::string& progress_json, double lease_seconds) override {
    const auto body =
        fenced(lease, "heartbeat",
               {{"token", lease.token}, {"progress", json::parse(progress_json)}, {"lease_seconds", lease_seconds}});
    if (!body) return LeaseVerdict::lease_lost;
    return body->at("verdict") == "cancelled" ? LeaseVerdict::cancelled : LeaseVerdict::proceed;
  }
  WriteVerdict complete(const JobLease& lease, const std::string& result_json) override {
    return written(fenced(lease, "complete", {{"token", lease.token}, {"result", json::parse(result_json)}}));
  }
  WriteVerdict fail(const JobLease& lease, const std::string& error, bool retryable) override {
    return written(fenced(lease, "fail", {{"token", lease.token}, {"error", error}, {"retryable", retryable}}));
  }
  WriteVerdict release(const JobLease& lease, const std::string& reason) override {
    return written(fenced(lease, "release", {{"token", lease.token}, {"reason", reason}}));
  }
  WriteVerdict note(const JobLease& lease, const std::string& reason) override {
    return written(fenced(lease, "note", {{"token", lease.token}, {"reason", reason}}));
  }

  std::optional<Bytes> fetch_checkpoint(const JobLease& lease) override { return download(checkpoint_route(lease)); }
  void store_checkpoint(const JobLease& lease, const Bytes& bytes) override {
    const std::string route = checkpoint_route(lease);
    const httplib::Result result = upload(route, bytes);
    if (result->status == 409) throw std::runtime_error("PUT " + route + ": " + error_text(result));
  }
  void drop_checkpoint(const JobLease& lease) override {
    const std::string route = checkpoint_route(lease);
    const httplib::Result result = request([&](httplib::Client& c) { return c.Delete(route, headers()); });
    if (!result) throw unavailable("DELETE checkpoint", result);
    if (result->status >= 500) throw QueueUnavailable("the server answered " + std::to_string(result->status));
  }

  PreparationTurn claim_preparation(const JobLease& lease, std::int64_t worker_id, double lock_seconds) override {
    const json body = post(
        "/v1/leases/families/" + lease.family_hash + "/claim",
        {{"job_id", lease.job_id}, {"token", lease.token}, {"worker_id", worker_id}, {"lock_seconds", lock_seconds}});
    const std::string turn = body.at("turn").get<std::string>();
    if (turn == "ready") return PreparationTurn::ready;
    if (turn == "yours") return PreparationTurn::yours;
    return PreparationTurn::busy;
  }
  std::optional<Bytes> fetch_prepared(const JobLease& lease) override {
    return download("/v1/leases/families/" + lease.family_hash + "/prepared");
  }
  void store_prepared(const JobLease& lease, std::int64_t worker_id, const Bytes& bytes,
                      std::int64_t preparation_particle_steps) override {
    const std::string route = "/v1/leases/families/" + lease.family_hash +
                              "/prepared?job_id=" + std::to_string(lease.job_id) + "&token=" + lease.token +
                              "&worker_id=" + std::to_string(worker_id) +
                              "&particle_steps=" + std::to_string(preparation_particle_steps);
    const httplib::Result result = upload(route, bytes);
    // Fenced on the family's lock (409: it expired and another worker holds it, or a state is
    // published already): not published, and this job goes on from its own preparation.
    if (result->status == 409) throw QueueUnavailable("PUT " + route + ": not published: " + error_text(result));
  }
  void abandon_preparation(const JobLease& lease, std::int64_t worker_id) override {
    post("/v1/leases/families/" + lease.family_hash + "/abandon", {{"worker_id", worker_id}});
  }
  void forget_prepared(const JobLease& lease) override {
    post("/v1/leases/families/" + lease.family_hash + "/forget", {{"job_id", lease.job_id}, {"token", lease.token}});
  }

 private:
  // One request on a pooled connection (see ConnectionPool).
  template <class Request> httplib::Result request(Request send) const { return m_connections.send(send); }
  httplib::Headers headers() const {
    httplib::Headers h;
    if (!m_token.empty()) h.emplace("Authorization", "Bearer " + m_token);
    return h;
  }
  static QueueUnavailable unavailable(const std::string& what, const httplib::Result& result) {
    return QueueUnavailable(what + ": the server does not answer (" + httplib::to_string(result.error()) + ")");
  }
  // The response when it is 2xx or 409; QueueUnavailable for no answer or a 5xx; runtime_error else.
  static const httplib::Result& checked(const httplib::Result& result, const std::string& what) {
    if (!result) throw unavailable(what, result);
    if (result->status >= 500) {
      throw QueueUnavailable(what + ": the server answered " + std::to_string(result->status) + ": " +
                             error_text(result));
    }
    if (result->status == 409 || (result->status >= 200 && result->status < 300)) return result;
    throw std::runtime_error(what + ": the server refused with " + std::to_string(result->status) + ": " +
                             error_text(result));
  }
  static json parse(const httplib::Result& result) {
    try {
      return json::parse(result->body);
    } catch (const json::exception& error) {
      throw QueueUnavailable(std::string("the server's answer is not JSON: ") + error.what());
    }
  }
  json post(const std::string& route, const json& body) const {
    const httplib::Result result =
        request([&](httplib::Client& c) { return c.Post(route, headers(), body.dump(), "application/json"); });
    checked(result, "POST " + route);
    if (result->status == 409) throw std::runtime_error("POST " + route + ": " + error_text(result));
    return parse(result);
  }
  // A fenced write: the body, or nullopt when the token lost the job (409).
  std::optional<json> fenced(const JobLease& lease, const char* verb, const json& body) const {
    const std::string route = "/v1/leases/" + std::to_string(lease.job_id) + "/" + verb;
    const httplib::Result result =
        request([&](httplib::Client& c) { return c.Post(route, headers(), body.dump(), "application/json"); });
    checked(result, "POST " + route);
    if (result->status == 409) return std::nullopt;
    return parse(result);
  }
  static WriteVerdict written(const std::optional<json>& body) {
    return body ? WriteVerdict::applied : WriteVerdict::lease_lost;
  }
  static std::string checkpoint_route(const JobLease& lease) {
    return "/v1/leases/" + std::to_string(lease.job_id) + "/checkpoint?token=" + lease.token;
  }
  // The state at `route`; nullopt when the server has none (404). A body whose content hash
  // differs from the header is damaged in transit: QueueUnavailable (fetched again later).
  std::optional<Bytes> download(const std::string& route) const {
    const httplib::Result result = request([&](httplib::Client& c) { return c.Get(route, headers()); });
    if (result && result->status == 404) return std::nullopt;
    checked(result, "GET " + route);
    if (result->status == 409) throw std::runtime_error("GET " + route + ": " + error_text(result));
    const std::string expected = result->get_header_value(k_content_hash_header);
    const std::string actual = hash128_hex(result->body);
    if (expected != actual) {
      throw QueueUnavailable("GET " + route + ": content hash " + actual + " differs from the server's " + expected);
    }
    return Bytes(result->body.begin(), result->body.end());
  }
  // The answer to a PUT of the state: 2xx or 409 (the callers say what a 409 means).
  httplib::Result upload(const std::string& route, const Bytes& bytes) const {
    const std::string body(bytes.begin(), bytes.end());
    httplib::Headers h = headers();
    h.emplace(k_content_hash_header, hash128_hex(body));
    httplib::Result result =
        request([&](httplib::Client& c) { return c.Put(route, h, body, "application/octet-stream"); });
    checked(result, "PUT " + route);
    return result;
  }

  std::string m_url;
  std::string m_token;
  mutable ConnectionPool m_connections;
};

}  // namespace

std::unique_ptr<JobQueue> open_http_queue(const std::string& url, const std::string& token_file,
                                          HttpQueueOptions options) {
  static const std::regex shape(R"(http://[^/\s]+)");
  if (!std::regex_match(url, shape)) {
    throw std::invalid_argument("--server must be http://HOST:PORT (no path), got '" + url + "'");
  }
  std::string token;
  if (!token_file.empty()) {
    const common::TokenFile file = common::read_token_file(token_file);
    if (file.warning) std::fprintf(stderr, "warning: %s\n", file.warning->c_str());
    token = file.token;
  }
  return std::make_unique<HttpQueue>(url, token, options);
}

}  // namespace jamflow::worker
