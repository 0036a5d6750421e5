// The API's replies and parameter readers.
#include "api_replies.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <string_view>

#include "jamflow/http/request_error.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/sweep/invalid_request.hpp"

namespace jamflow::http {

using nlohmann::json;

namespace {

constexpr int k_queue_full_retry_after_s = 60;  // Retry-After of a 429 for a full queue

}  // namespace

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

int json_depth(const std::string& text) {
  int depth = 0, max_depth = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"')
      in_string = true;
    else if (c == '[' || c == '{')
      max_depth = std::max(max_depth, ++depth);
    else if (c == ']' || c == '}')
      --depth;
  }
  return max_depth;
}

json parse_json_body(const std::string& body) {
  if (json_depth(body) > k_max_json_depth) {
    throw RequestError(400, std::nullopt,
                       "the request nests deeper than " + std::to_string(k_max_json_depth) + " levels");
  }
  try {
    return json::parse(body);
  } catch (const json::exception& e) {  // syntax errors, and numbers beyond double range
    throw RequestError(400, std::nullopt, std::string("malformed JSON: ") + e.what());
  }
}

std::int64_t parse_id(const std::string& text, const std::string& field) {
  std::int64_t id = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || ptr != text.data() + text.size() || id < 1) {
    throw RequestError(404, field, "no such id: " + text);
  }
  return id;
}

bool query_flag(const httplib::Request& req, const std::string& key) {
  if (!req.has_param(key)) return false;
  const std::string text = req.get_param_value(key);
  if (text == "true" || text == "1") return true;
  if (text == "false" || text == "0") return false;
  throw RequestError(400, key, key + " must be true, false, 1 or 0; got '" + text + "'");
}

sweep::PressureSource query_pressure_source(const httplib::Request& req) {
  if (!req.has_param("source")) return sweep::PressureSource::static_relaxed;
  const std::string text = req.get_param_value("source");
  const auto source = sweep::parse_pressure_source(text);
  if (req.get_param_value_count("source") > 1 || !source) {
    throw RequestError(400, "source",
                       std::string("source must be one of ") + sweep::k_pressure_source_values +
                           " (given once); got '" + text + "'");
  }
  return *source;
}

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

}  // namespace jamflow::http
