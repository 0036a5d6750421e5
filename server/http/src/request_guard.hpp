// The checks every request passes before routing: Host (DNS rebinding), Origin on mutating
// requests (cross-site forms and fetches), Content-Type on bodies, and the bearer token.
// Pure functions of the request's headers; api_server.cpp turns a refusal into its JSON body.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "jamflow/http/server.hpp"  // constant_time_equal

namespace jamflow::http {

struct GuardPolicy {
  // Host names (or addresses) accepted besides the loopback names and the address a request
  // arrived on (--allow-host); compared case-insensitively, without the port.
  std::vector<std::string> allowed_hosts;
  // Origins ("scheme://host[:port]") accepted on mutating requests besides the server's own
  // (--allow-origin).
  std::vector<std::string> allowed_origins;
  std::optional<std::string> token;  // when set, mutating requests need "Authorization: Bearer <token>"
};

// The headers a check looks at (absent headers are empty strings with present = false).
struct GuardedRequest {
  std::string method;
  std::optional<std::string> host;
  std::optional<std::string> origin;
  std::optional<std::string> content_type;
  std::optional<std::string> authorization;
  std::string local_addr;  // the address the connection arrived on
  bool has_body = false;   // a Content-Length above 0, or a Transfer-Encoding
};

struct Refusal {
  int status;
  std::string field;  // the header at fault
  std::string message;
};

// POST, PUT, PATCH and DELETE: the requests that change something.
bool is_mutating(std::string_view method);

// The host part of a Host header value ("[::1]:8080" -> "::1", "Example:80" -> "example"),
// lower-cased; empty when malformed.
std::string host_of(std::string_view host_header);

// The first refusal in the order Host, Origin, Content-Type, Authorization; nullopt when the
// request may proceed. A missing Host header is accepted (no browser omits it; HTTP/1.0 tools
// may).
std::optional<Refusal> check_request(const GuardedRequest& request, const GuardPolicy& policy);

// True when an Authorization header value is "Bearer <token>": the scheme in any case (RFC 7235),
// spaces or tabs around the token, the token compared in constant time.
bool bearer_token_matches(std::string_view header_value, std::string_view token);

}  // namespace jamflow::http
