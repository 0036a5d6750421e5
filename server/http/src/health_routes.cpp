// The server's health: GET /healthz (the store fit to serve) and GET /metrics (Prometheus text).
#include "routes.hpp"

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api_replies.hpp"
#include <filesystem>
#include <sys/statvfs.h>

#include "jamflow/store/job_store.hpp"
#include "views.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;

constexpr double k_min_free_bytes = 8.0 * 1024 * 1024;  // below this /healthz calls the disk full

// What makes the store unfit to serve: the file replaced or deleted, a failed start-up check,
// a disk with (nearly) no room left.
std::vector<std::string> store_problems(const ApiContext& context) {
  std::vector<std::string> problems;
  if (auto changed = context.db_identity.changed())
    problems.push_back(*changed + "; restart the server on the right file");
  if (context.startup_check != "ok") {
    problems.push_back("PRAGMA quick_check of '" + context.options.db_path +
                       "' at start-up found: " + context.startup_check);
  }
  const std::filesystem::path folder = std::filesystem::absolute(context.options.db_path).parent_path();
  struct statvfs disk {};
  if (::statvfs(folder.c_str(), &disk) == 0) {
    const double free_bytes = static_cast<double>(disk.f_bavail) * static_cast<double>(disk.f_frsize);
    if (free_bytes < k_min_free_bytes) {
      problems.push_back("the disk holding '" + context.options.db_path + "' has " +
                         std::to_string(static_cast<long long>(free_bytes)) + " bytes free (below " +
                         std::to_string(static_cast<long long>(k_min_free_bytes)) + ")");
    }
  }
  return problems;
}

}  // namespace

void install_health_routes(RouteTable& routes, ApiContext& context) {
  routes.get("/healthz", guarded([&context](const httplib::Request&, httplib::Response& res) {
               std::vector<std::string> problems = store_problems(context);
               if (problems.empty()) {
                 try {
                   context.store.metrics();  // proves the database answers
                 } catch (const store::StoreError& e) {
                   problems.push_back(std::string("the database does not answer: ") + e.what());
                 }
               }
               json body{{"status", problems.empty() ? "ok" : "unhealthy"},
                         {"schema_version", store::JobStore::schema_version()},
                         {"data_dir", context.options.data_dir}};
               if (!problems.empty()) body["problems"] = problems;
               write_json(res, problems.empty() ? 200 : 503, body);
             }));
  routes.get("/metrics", guarded([&context](const httplib::Request&, httplib::Response& res) {
               res.set_content(metrics_text(context.store), "text/plain; version=0.0.4");
             }));
}

}  // namespace jamflow::http
