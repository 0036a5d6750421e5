// The route table: registration and lookup.
#include "route_table.hpp"

#include <algorithm>
#include <utility>

namespace jamflow::http {

bool RouteTable::Route::allows(const std::string& method) const {
  const auto has = [this](const char* m) { return std::find(methods.begin(), methods.end(), m) != methods.end(); };
  return has(method.c_str()) || (method == "HEAD" && has("GET"));
}

std::string RouteTable::Route::allow() const {
  std::string out;
  for (const char* m : {"GET", "POST", "PUT", "DELETE"}) {  // one order, whatever the registration's
    if (std::find(methods.begin(), methods.end(), m) != methods.end())
      out += (out.empty() ? "" : ", ") + std::string(m);
  }
  return out;
}

void RouteTable::list(const std::string& method, const std::string& pattern) {
  auto row = std::find_if(m_routes.begin(), m_routes.end(), [&](const Route& r) { return r.pattern_text == pattern; });
  if (row == m_routes.end()) {
    m_routes.push_back({pattern, std::regex(pattern), {}});
    row = std::prev(m_routes.end());
  }
  if (std::find(row->methods.begin(), row->methods.end(), method) == row->methods.end()) row->methods.push_back(method);
}

void RouteTable::get(const std::string& pattern, httplib::Server::Handler handler) {
  list("GET", pattern);
  m_server.Get(pattern, std::move(handler));
}

void RouteTable::post(const std::string& pattern, httplib::Server::Handler handler) {
  list("POST", pattern);
  m_server.Post(pattern, std::move(handler));
}

void RouteTable::post(const std::string& pattern, httplib::Server::HandlerWithContentReader handler) {
  list("POST", pattern);
  m_server.Post(pattern, std::move(handler));
}

void RouteTable::put(const std::string& pattern, httplib::Server::HandlerWithContentReader handler) {
  list("PUT", pattern);
  m_server.Put(pattern, std::move(handler));
}

void RouteTable::del(const std::string& pattern, httplib::Server::Handler handler) {
  list("DELETE", pattern);
  m_server.Delete(pattern, std::move(handler));
}

const RouteTable::Route* RouteTable::find(const std::string& path) const {
  for (const auto& r : m_routes) {
    if (std::regex_match(path, r.pattern)) return &r;
  }
  return nullptr;
}

}  // namespace jamflow::http
