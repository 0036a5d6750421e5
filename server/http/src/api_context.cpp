// The handlers' shared readers.
#include "api_context.hpp"

#include "api_replies.hpp"
#include "jamflow/http/request_error.hpp"

namespace jamflow::http {

sweep::SweepGroup ApiContext::group_or_404(const std::string& id_text, const std::string& field) const {
  const std::int64_t id = parse_id(id_text, field);
  auto group = sweep::load_group(store, id);
  if (!group) throw RequestError(404, field, "no sweep with id " + std::to_string(id));
  return std::move(*group);
}

std::string ApiContext::read_capped_body(httplib::Response& res, const httplib::ContentReader& reader) const {
  std::string body;
  std::size_t received = 0;
  bool too_big = false;
  const bool read = reader([&](const char* data, std::size_t length) {
    received += length;
    if (received > options.max_body_bytes) {
      too_big = true;
      body.clear();
      return received <= 4 * options.max_body_bytes;
    }
    body.append(data, length);
    return true;
  });
  if (too_big || res.status == 413) {
    throw RequestError(413, std::nullopt,
                       "the request body exceeds " + std::to_string(options.max_body_bytes) + " bytes");
  }
  if (!read) throw RequestError(400, std::nullopt, "the request body could not be read");
  return body;
}

}  // namespace jamflow::http
