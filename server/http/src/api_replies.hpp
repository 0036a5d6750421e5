// What every route handler of the API answers with: JSON bodies, the one exception handler that
// turns an error into {error, field} and its status (docs/api.md), and the readers of the path
// and query parameters that more than one resource takes.
#pragma once

#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/pressure_source.hpp"

namespace jamflow::http {

inline constexpr int k_max_json_depth = 64;  // a body nested deeper is refused before it is parsed

double now_seconds();
void write_json(httplib::Response& res, int status, const nlohmann::json& body);
void write_error_body(httplib::Response& res, int status, const std::optional<std::string>& field,
                      const std::string& message);
// The one exception handler: every error a handler raises becomes a status and a JSON body
// (RequestError its own status; InvalidRequest and SceneError 400 naming the field; a full queue
// 429; a busy store 503, a full disk 507; anything else 500).
void write_error(httplib::Response& res, const std::exception_ptr& error);

// A handler whose exceptions go to write_error.
template <class Handler> auto guarded(Handler handler) {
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
int json_depth(const std::string& text);
// A request body as JSON: RequestError(400) when it nests deeper than k_max_json_depth or is
// malformed (a syntax error, a number beyond double range).
nlohmann::json parse_json_body(const std::string& body);
// A path id: a positive integer, else RequestError(404, field).
std::int64_t parse_id(const std::string& text, const std::string& field = "id");
// ?key=true|false|1|0; absent is false. Anything else is a 400 naming the allowed spellings.
bool query_flag(const httplib::Request& req, const std::string& key);
// ?source=static|arrested, given at most once; absent is static (sweep/pressure_source.hpp).
sweep::PressureSource query_pressure_source(const httplib::Request& req);
// ?state=queued,failed (or state=queued&state=failed): the states to list; empty for all.
// Unknown or empty names, in any of the values, are a 400 that names the allowed ones.
std::vector<store::JobState> query_states(const httplib::Request& req);

}  // namespace jamflow::http
