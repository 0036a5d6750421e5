// Host, Origin, Content-Type and bearer-token checks (docs/security.md says why each exists).
#include "request_guard.hpp"

#include <algorithm>
#include <cctype>

namespace jamflow::http {

namespace {

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

bool is_loopback_name(const std::string& host) {
  if (host == "localhost" || host == "::1" || host == "0:0:0:0:0:0:0:1") return true;
  // 127.0.0.0/8 in dotted-quad form.
  return host.rfind("127.", 0) == 0 && host.find_first_not_of("0123456789.") == std::string::npos &&
         std::count(host.begin(), host.end(), '.') == 3;
}

bool host_allowed(const std::string& host, const GuardedRequest& request, const GuardPolicy& policy) {
  if (host.empty()) return false;
  if (is_loopback_name(host)) return true;
  // The address the connection arrived on: what a client that typed the server's address sends.
  if (!request.local_addr.empty() && host == lower(request.local_addr)) return true;
  return std::any_of(policy.allowed_hosts.begin(), policy.allowed_hosts.end(),
                     [&](const std::string& allowed) { return lower(allowed) == host; });
}

// "application/json" with optional parameters ("; charset=utf-8"), case-insensitive.
bool is_json_media_type(std::string_view content_type) {
  const std::string type = lower(trim(content_type.substr(0, content_type.find(';'))));
  return type == "application/json";
}

std::optional<Refusal> check_authorization(const GuardedRequest& request, const GuardPolicy& policy) {
  if (!policy.token || !is_mutating(request.method)) return std::nullopt;
  const Refusal refusal{401, "Authorization", "this request needs the header Authorization: Bearer <token>"};
  if (!request.authorization || !bearer_token_matches(*request.authorization, *policy.token)) return refusal;
  return std::nullopt;
}

}  // namespace

bool is_mutating(std::string_view method) {
  return method == "POST" || method == "PUT" || method == "PATCH" || method == "DELETE";
}

std::string host_of(std::string_view host_header) {
  const std::string_view value = trim(host_header);
  if (value.empty()) return {};
  if (value.front() == '[') {
    const auto close = value.find(']');
    if (close == std::string_view::npos) return {};
    const std::string_view rest = value.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return {};
    return lower(value.substr(1, close - 1));
  }
  const auto colon = value.find(':');
  if (colon != std::string_view::npos && value.find(':', colon + 1) != std::string_view::npos) {
    return lower(value);  // a bare IPv6 address (not valid in Host, but unambiguous)
  }
  return lower(value.substr(0, colon));
}

std::optional<Refusal> check_request(const GuardedRequest& request, const GuardPolicy& policy) {
  if (request.host) {
    const std::string host = host_of(*request.host);
    if (!host_allowed(host, request, policy)) {
      return Refusal{403, "Host",
                     "the Host '" + *request.host +
                         "' is not one this server answers to (loopback names, the address it listens on, "
                         "and --allow-host names); a foreign Host is how DNS rebinding reaches a local server"};
    }
  }
  if (request.origin && is_mutating(request.method)) {
    const std::string origin = lower(trim(*request.origin));
    const bool same_origin = request.host && (origin == "http://" + lower(trim(*request.host)) ||
                                              origin == "https://" + lower(trim(*request.host)));
    const bool listed = std::any_of(policy.allowed_origins.begin(), policy.allowed_origins.end(),
                                    [&](const std::string& allowed) { return lower(allowed) == origin; });
    if (!same_origin && !listed) {
      return Refusal{403, "Origin",
                     "requests that change something are refused from the Origin '" + *request.origin +
                         "': only pages served by this server (or --allow-origin origins) may send them"};
    }
  }
  if (request.has_body && (!request.content_type || !is_json_media_type(*request.content_type))) {
    return Refusal{415, "Content-Type",
                   "a request body must be sent with Content-Type: application/json, got " +
                       (request.content_type ? "'" + *request.content_type + "'" : std::string("none"))};
  }
  return check_authorization(request, policy);
}

bool bearer_token_matches(std::string_view header_value, std::string_view token) {
  // RFC 7235: the scheme is case-insensitive; one or more spaces separate it from the token.
  const std::string_view header = trim(header_value);
  const std::string_view scheme = "bearer";
  if (header.size() <= scheme.size() || lower(header.substr(0, scheme.size())) != scheme ||
      (header[scheme.size()] != ' ' && header[scheme.size()] != '\t')) {
    return false;
  }
  return constant_time_equal(trim(header.substr(scheme.size())), token);
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  const std::size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0U : 1U;
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = static_cast<unsigned char>(i < a.size() ? a[i] : 0);
    const auto y = static_cast<unsigned char>(i < b.size() ? b[i] : 0);
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

}  // namespace jamflow::http
