// The analysis of one sweep: GET /v1/sweeps/{id}/flux, fc, pressure, collapse and continuum,
// and the continuum model alone, POST /v1/continuum (docs/api.md).
#include "routes.hpp"

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api_replies.hpp"
#include "continuum_view.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/search/search_driver.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "jamflow/sweep/sweep_request.hpp"
#include "query_number.hpp"
#include "views.hpp"

namespace jamflow::http {

using nlohmann::json;

void install_analysis_routes(RouteTable& routes, ApiContext& context) {
  routes.get(R"(/v1/sweeps/([^/]+)/flux)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const auto group = context.group_or_404(req.matches[1]);
               write_json(res, 200, flux_json(group.root.id, sweep::load_points(context.store, group)));
             }));
  routes.get(R"(/v1/sweeps/([^/]+)/fc)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const auto group = context.group_or_404(req.matches[1]);
               const auto points = sweep::load_points(context.store, group);
               json search = nullptr;
               if (auto request = sweep::stored_fc_search(group.request)) {
                 search = search::search_report(*request, points, group.root.cancelled_at.has_value(),
                                                context.store.computed_particle_steps(group.root.id));
               }
               write_json(res, 200, fc_json(group.root.id, points, std::move(search)));
             }));
  routes.get(R"(/v1/sweeps/([^/]+)/pressure)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const auto group = context.group_or_404(req.matches[1]);
               const auto fit_min = query_number(req, "fit_min", 0.0, 1.0);
               const auto fit_max = query_number(req, "fit_max", 0.0, 1.0);
               const sweep::PressureSource source = query_pressure_source(req);
               write_json(
                   res, 200,
                   pressure_json(group.root.id, sweep::load_points(context.store, group), source, fit_min, fit_max));
             }));
  routes.get(R"(/v1/sweeps/([^/]+)/collapse)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const auto group = context.group_or_404(req.matches[1]);
               PhiCSource phi_c;
               phi_c.query = query_number(req, "phi_c", 0.0, SceneLimits::phi0_max);
               // Each H with its own phi_c unless the query gives one or asks for the combined fit
               // (phi_c_per_H=false): channels jam at their own phi_c(H), and the combined fit over
               // several H is no one channel's (docs/analysis.md, "pressure").
               phi_c.per_H = req.has_param("phi_c_per_H") ? query_flag(req, "phi_c_per_H") : !phi_c.query.has_value();
               phi_c.source = query_pressure_source(req);
               const double eps_max = query_number(req, "eps_max", 0.0, 100.0).value_or(1.0);
               std::vector<sweep::JobPoint> pressure;
               if (req.has_param("pressure_sweep")) {
                 const auto pressure_group =
                     context.group_or_404(req.get_param_value("pressure_sweep"), "pressure_sweep");
                 pressure = sweep::load_points(context.store, pressure_group);
                 phi_c.pressure_points = &pressure;
                 phi_c.pressure_sweep = pressure_group.root.id;
               }
               auto points = sweep::load_points(context.store, group);
               json with = json::array();
               if (req.has_param("with")) {
                 // ?with=ID[,ID...]: other sweeps' points join the tables (e.g. Q(f) grids of several H
                 // beside an f_c search); a job shared by two sweeps counts once.
                 std::set<std::int64_t> seen;
                 for (const auto& p : points) seen.insert(p.id);
                 const std::string text = req.get_param_value("with");
                 std::size_t start = 0;
                 while (true) {
                   const std::size_t comma = text.find(',', start);
                   const auto other = context.group_or_404(
                       text.substr(start, comma == std::string::npos ? std::string::npos : comma - start), "with");
                   with.push_back(other.root.id);
                   for (auto& p : sweep::load_points(context.store, other)) {
                     if (seen.insert(p.id).second) points.push_back(std::move(p));
                   }
                   if (comma == std::string::npos) break;
                   start = comma + 1;
                 }
               }
               auto answer = collapse_json(group.root.id, points, phi_c, eps_max);
               answer["with"] = std::move(with);
               write_json(res, 200, answer);
             }));
  routes.get(
      R"(/v1/sweeps/([^/]+)/continuum)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
        const auto group = context.group_or_404(req.matches[1]);
        write_json(res, 200,
                   continuum_sweep_json(group.root.id, sweep::group_jobs(context.store, group), continuum_query(req)));
      }));
  routes.post("/v1/continuum",
              [&context](const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
                try {
                  write_json(res, 200, continuum_model_json(parse_json_body(context.read_capped_body(res, reader))));
                } catch (...) {
                  write_error(res, std::current_exception());
                }
              });
}

}  // namespace jamflow::http
