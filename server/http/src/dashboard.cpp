// Serves the embedded dashboard files with strict headers, or a page that says how to build them.
#include "dashboard.hpp"

#include <algorithm>
#include <string>

#include <nlohmann/json.hpp>

#include "dashboard_assets.hpp"

namespace jamflow::http {

namespace {

// Scripts, styles, images and requests only from this server; no inline code, no framing.
constexpr const char* k_content_security_policy =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; connect-src 'self'; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

void set_page_headers(httplib::Response& res) {
  res.set_header("Content-Security-Policy", k_content_security_policy);
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Referrer-Policy", "no-referrer");
  res.set_header("X-Frame-Options", "DENY");
  res.set_header("Cross-Origin-Opener-Policy", "same-origin");
  // The files change with the server binary; revalidating is cheap on loopback.
  res.set_header("Cache-Control", "no-cache");
}

const DashboardAsset* find_asset(std::string_view name) {
  for (const auto& asset : dashboard_assets()) {
    if (asset.name == name) return &asset;
  }
  return nullptr;
}

std::string html_escape(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string not_built_page() {
  return "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>jamflow: no "
         "dashboard</title></head>\n"
         "<body><h1>This jamflow-server was built without its dashboard</h1>\n<p>" +
         html_escape(dashboard_build_note()) +
         "</p>\n<p>To build it: install Node.js and npm (<code>scripts/install-deps</code> does), run "
         "<code>npm ci</code> in <code>web/</code>, then rebuild the server "
         "(<code>cmake --build build --target jamflow-server</code>) and restart it.</p>\n"
         "<p>The API works without it: <a href=\"/v1/sweeps\">/v1/sweeps</a>, <a href=\"/healthz\">/healthz</a>, "
         "docs/api.md.</p></body></html>\n";
}

// Sends bytes that outlive the response as they are. A content provider, not set_content:
// cpp-httplib 0.11 brotli-compresses every body set with set_content for a browser that accepts
// br, at brotli's slowest quality (about 0.9 s for app.js on this host); a provider of known
// length is sent uncompressed.
void send_as_is(httplib::Response& res, std::string_view bytes, const std::string& content_type) {
  res.set_content_provider(bytes.size(), content_type,
                           [bytes](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             if (offset < bytes.size()) {
                               sink.write(bytes.data() + offset, std::min(length, bytes.size() - offset));
                             }
                             return true;
                           });
}

void serve(httplib::Response& res, std::string_view name) {
  set_page_headers(res);
  if (const auto* asset = find_asset(name)) {
    res.status = 200;
    send_as_is(res, asset->bytes, std::string(asset->content_type));
    return;
  }
  if (name == "index.html") {
    res.status = 200;
    static const std::string page = not_built_page();
    send_as_is(res, page, "text/html; charset=utf-8");
    return;
  }
  res.status = 404;
  const nlohmann::json body = {{"error", "no such dashboard file: " + std::string(name)}, {"field", nullptr}};
  res.set_content(body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "application/json");
}

}  // namespace

void install_dashboard(RouteTable& routes) {
  const auto page = [](const httplib::Request&, httplib::Response& res) { serve(res, "index.html"); };
  routes.get("/", page);
  routes.get("/index.html", page);
  routes.get(R"(/dashboard/([^/]+))",
             [](const httplib::Request& req, httplib::Response& res) { serve(res, req.matches[1].str()); });
}

}  // namespace jamflow::http
