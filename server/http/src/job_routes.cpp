// One job: GET /v1/jobs/{id} (docs/api.md).
#include "routes.hpp"

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api_replies.hpp"
#include "jamflow/http/request_error.hpp"
#include "views.hpp"

namespace jamflow::http {

void install_job_routes(RouteTable& routes, ApiContext& context) {
  routes.get(R"(/v1/jobs/([^/]+))", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const std::int64_t id = parse_id(req.matches[1]);
               const auto detail = context.store.get_job(id);
               if (!detail) throw RequestError(404, "id", "no job with id " + std::to_string(id));
               write_json(res, 200, job_json(*detail));
             }));
}

}  // namespace jamflow::http
