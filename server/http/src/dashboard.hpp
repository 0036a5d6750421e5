// The browser dashboard: the page at / and its files at /dashboard/<name> (docs/dashboard.md).
#pragma once

#include <httplib.h>

namespace jamflow::http {

// The paths install_dashboard serves, for the server's route table (GET only).
inline constexpr const char* k_dashboard_paths = R"(/|/index\.html|/dashboard/[^/]+)";

// Registers GET / and GET /dashboard/<name>. Every answer carries a self-only
// Content-Security-Policy and nosniff; when the server was built without the dashboard, / is a
// plain page that says how to build it and the API is unaffected.
void install_dashboard(httplib::Server& server);

}  // namespace jamflow::http
