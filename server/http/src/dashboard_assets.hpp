// The dashboard's static files, embedded at build time by dashboard_assets.cmake (which writes
// the definitions from web/ into the build folder).
#pragma once

#include <span>
#include <string_view>

namespace jamflow::http {

struct DashboardAsset {
  std::string_view name;          // file name under /dashboard/, e.g. "app.js"
  std::string_view content_type;  // e.g. "text/javascript; charset=utf-8"
  std::string_view bytes;
};

// Every embedded file; empty when the server was built without the dashboard.
std::span<const DashboardAsset> dashboard_assets();
// Why the dashboard is missing (empty when it is embedded): what to install or run.
std::string_view dashboard_build_note();

}  // namespace jamflow::http
