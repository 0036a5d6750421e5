// The server's one route table: each row registers its handler on the HTTP server and is what
// the pre-routing check answers 404 (no row's pattern matches the path) and 405 (the row has no
// handler for the method, with its Allow header) from. A route that is registered is listed;
// no list to keep beside the handlers.
#pragma once

#include <regex>
#include <string>
#include <vector>

#include <httplib.h>

namespace jamflow::http {

class RouteTable {
 public:
  // The methods registered on one path pattern. HEAD is allowed wherever GET is.
  struct Route {
    std::string pattern_text;
    std::regex pattern;
    std::vector<std::string> methods;
    bool allows(const std::string& method) const;
    std::string allow() const;  // "GET, POST": the Allow header of a 405
  };

  explicit RouteTable(httplib::Server& server) : m_server(server) {}
  RouteTable(const RouteTable&) = delete;
  RouteTable& operator=(const RouteTable&) = delete;

  void get(const std::string& pattern, httplib::Server::Handler handler);
  void post(const std::string& pattern, httplib::Server::Handler handler);
  // A handler that reads its body itself as it arrives (a capped or a streamed body).
  void post(const std::string& pattern, httplib::Server::HandlerWithContentReader handler);
  void put(const std::string& pattern, httplib::Server::HandlerWithContentReader handler);
  void del(const std::string& pattern, httplib::Server::Handler handler);

  // The row whose pattern matches the whole path, nullptr for none. Rows are filled before the
  // server listens and only read afterwards.
  const Route* find(const std::string& path) const;
  httplib::Server& server() { return m_server; }

 private:
  void list(const std::string& method, const std::string& pattern);
  httplib::Server& m_server;
  std::vector<Route> m_routes;
};

}  // namespace jamflow::http
