// What the route handlers share: the server's options, its store, its search driver, and the
// two readers every resource uses (a sweep by id, a capped body). Owned by ApiServer; the
// handlers hold a reference.
#pragma once

#include <string>
#include <vector>

#include <httplib.h>

#include "jamflow/common/file_identity.hpp"
#include "jamflow/http/server.hpp"
#include "jamflow/search/search_driver.hpp"
#include "jamflow/store/job_store.hpp"
#include "jamflow/sweep/job_points.hpp"

namespace jamflow::http {

struct ApiContext {
  const ServerOptions& options;
  store::JobStore& store;
  search::FcSearchDriver& driver;
  const common::FileIdentity& db_identity;  // the file opened at start-up
  const std::string& startup_check;         // PRAGMA quick_check at start-up: "ok" or the defects

  // The sweep (with its fc_search children) of a path id; RequestError(404, field) when none.
  sweep::SweepGroup group_or_404(const std::string& id_text, const std::string& field = "id") const;
  // The body, counted as it arrives (cpp-httplib 0.11 does not cap chunked bodies itself): past
  // options.max_body_bytes nothing more is kept; up to 4 times the cap is still read and dropped,
  // so a client that sends a little too much reads its 413 instead of a reset; beyond that the
  // connection is cut. Every JSON route with a body reads it through here.
  std::string read_capped_body(httplib::Response& res, const httplib::ContentReader& reader) const;
};

}  // namespace jamflow::http
