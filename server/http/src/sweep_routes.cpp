// The sweeps resource: POST and GET /v1/sweeps, GET and DELETE /v1/sweeps/{id}, and the jobs
// of one, GET /v1/sweeps/{id}/jobs (docs/api.md).
#include "routes.hpp"

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "api_replies.hpp"
#include "jamflow/sweep/sweep_request.hpp"
#include "views.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;

void submit(ApiContext& context, httplib::Response& res, const httplib::ContentReader& reader) {
  const json doc = parse_json_body(context.read_capped_body(res, reader));
  const sweep::SweepPlan plan = sweep::parse_sweep_request(doc, context.options.max_jobs_per_sweep);
  store::SweepSubmission submission;
  submission.name = plan.name;
  submission.request_json = doc.dump();
  submission.priority = plan.priority;
  submission.max_attempts = plan.max_attempts;
  submission.scenes = plan.scenes;
  submission.max_queued_jobs = context.options.max_queued_jobs;
  const auto result = context.store.submit_sweep(submission);
  write_json(res, 201,
             {{"id", result.sweep_id},
              {"jobs", result.jobs},
              {"reused", result.reused},
              {"kind", plan.fc_search ? "fc_search" : "grid"}});
}

}  // namespace

void install_sweep_routes(RouteTable& routes, ApiContext& context) {
  routes.post("/v1/sweeps",
              [&context](const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
                try {
                  submit(context, res, reader);
                } catch (...) {
                  write_error(res, std::current_exception());
                }
              });
  routes.get("/v1/sweeps", guarded([&context](const httplib::Request&, httplib::Response& res) {
               // Two queries whatever the store holds (the dashboard polls this every 3 s).
               json sweeps = json::array();
               const double now = now_seconds();
               const auto steps = context.store.computed_particle_steps_of_every_sweep();
               for (const auto& group : sweep::sweep_groups(context.store.list_sweeps())) {
                 const auto found = steps.find(group.root.id);
                 sweeps.push_back(sweep_json(group, now, found == steps.end() ? 0 : found->second));
               }
               write_json(res, 200, {{"sweeps", sweeps}});
             }));
  routes.get(R"(/v1/sweeps/([^/]+))", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const sweep::SweepGroup group = context.group_or_404(req.matches[1]);
               write_json(res, 200,
                          sweep_json(group, now_seconds(), context.store.computed_particle_steps(group.root.id)));
             }));
  routes.del(R"(/v1/sweeps/([^/]+))", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const sweep::SweepGroup group = context.group_or_404(req.matches[1]);
               store::CancelResult total;
               // Children first, so that jobs they share with the parent are cancelled, not kept.
               std::vector<std::int64_t> order;
               for (const auto& child : group.children) order.push_back(child.id);
               order.push_back(group.root.id);
               context.driver.exclusive([&] {
                 for (std::int64_t id : order) {
                   if (auto r = context.store.cancel_sweep(id)) {
                     total.cancelled += r->cancelled;
                     total.stopping += r->stopping;
                     if (id == group.root.id) total.kept += r->kept;
                   }
                 }
               });
               write_json(res, 200,
                          {{"id", group.root.id},
                           {"cancelled", total.cancelled},
                           {"stopping", total.stopping},
                           {"kept", total.kept}});
             }));
  routes.get(R"(/v1/sweeps/([^/]+)/jobs)", guarded([&context](const httplib::Request& req, httplib::Response& res) {
               const auto group = context.group_or_404(req.matches[1]);
               const auto states = query_states(req);
               write_json(res, 200,
                          sweep_jobs_json(group.root.id, context.store.list_sweep_jobs(group.root.id, states)));
             }));
}

}  // namespace jamflow::http
