// The browser dashboard: the page at / and its files at /dashboard/<name> (docs/dashboard.md).
#pragma once

#include "route_table.hpp"

namespace jamflow::http {

// Registers GET / and GET /dashboard/<name>. Every answer carries a self-only
// Content-Security-Policy and nosniff; when the server was built without the dashboard, / is a
// plain page that says how to build it and the API is unaffected.
void install_dashboard(RouteTable& routes);

}  // namespace jamflow::http
