// The lease API (/v1/leases/...): remote workers claim, heartbeat, complete, fail and release
// jobs over HTTP, fenced on the lease token exactly as the store's own calls are, and upload and
// download checkpoints and prepared states with a content hash the receiver checks. Every
// request is short (no long polls: cpp-httplib keeps one thread per connection). Documented in
// docs/api.md ("Lease API").
//
// Always authenticated: with a token every lease request (GET and PUT included) needs
// "Authorization: Bearer <token>"; without one the API answers only on a loopback address and
// refuses (403) on any other bind address.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace httplib {
class Server;
}
namespace jamflow::store {
class JobStore;
}

namespace jamflow::http {

class RouteTable;

struct LeaseApiOptions {
  std::string data_dir;  // checkpoints DIR/<job hash>.ckpt, prepared states DIR/prepared-<family>.ckpt
  std::string bind;      // the server's bind address (loopback or not)
  std::optional<std::string> token;
  std::size_t max_state_bytes = std::size_t{64} << 20;  // largest checkpoint or prepared state accepted
};

// A PUT of a checkpoint or prepared state: its body is bytes (application/octet-stream), checked
// by content hash, not JSON; the request guard's JSON-body rule does not apply to it.
bool is_lease_state_upload(const std::string& method, const std::string& path, const std::string& content_type);
// The paths of those uploads (PUT): /v1/leases/{job}/checkpoint, /v1/leases/families/{family}/prepared.
bool is_lease_state_path(std::string_view path);

// The routes' state; it must outlive the server it is installed on, and the store it.
class LeaseApi {
 public:
  LeaseApi(store::JobStore& store, LeaseApiOptions options);
  ~LeaseApi();
  LeaseApi(const LeaseApi&) = delete;
  LeaseApi& operator=(const LeaseApi&) = delete;
  // Registers the /v1/leases/... handlers in the server's route table.
  void install(RouteTable& routes);

 private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_address(const std::string& address);

}  // namespace jamflow::http
