// Receives a lease state upload (a job's checkpoint, a family's prepared state) the way a
// 64 MiB body should be: streamed to a temporary file of its own beside the target (mkstemp, so
// parallel uploads of one state never share a name), capped and hashed as it arrives, and
// renamed onto the target only once it is whole and matches its X-Content-Hash. No copy of the
// body is kept in memory.
#pragma once

#include <httplib.h>

#include <cstddef>
#include <string>

#include "jamflow/common/file_io.hpp"

namespace jamflow::http {

// A received state not yet in place. Its temporary file is removed by the destructor unless
// install() moved it onto the target.
class ReceivedState {
 public:
  ReceivedState(ReceivedState&& other) noexcept;
  ReceivedState& operator=(ReceivedState&&) = delete;
  ReceivedState(const ReceivedState&) = delete;
  ReceivedState& operator=(const ReceivedState&) = delete;
  ~ReceivedState();

  std::size_t bytes() const { return m_bytes; }
  const std::string& content_hash() const { return m_content_hash; }
  // Renames the file onto the target, atomically (a reader sees the old state or the new one).
  // RequestError 503 or 507 when the data folder refuses (see throw_storage_fault).
  void install();

 private:
  friend ReceivedState receive_state(const httplib::Request&, const httplib::ContentReader&, const std::string&,
                                     std::size_t);
  explicit ReceivedState(std::string target);
  int append(const char* data, std::size_t size);  // 0, or the errno of the failed write
  void finish(std::size_t bytes, std::string content_hash);

  std::string m_target;
  std::string m_temporary;
  common::FileDescriptor m_fd;
  bool m_installed = false;
  std::size_t m_bytes = 0;
  std::string m_content_hash;
};

// Reads the request's body (any framing: Content-Length, chunked, or until the end of the
// connection) into a temporary file beside `target`. Call it only after the request's lease was
// checked: nothing of the body is read before. Throws RequestError: 400 without X-Content-Hash
// or for a body that ended early, 408 for one slower than the request deadline allows, 413 for
// one over max_bytes (a declared Content-Length is refused before a byte is read, a streamed
// body as soon as it passes the cap), 422 when the content hash differs, 503 or 507 when the
// data folder cannot take the file.
ReceivedState receive_state(const httplib::Request& req, const httplib::ContentReader& reader,
                            const std::string& target, std::size_t max_bytes);

// A write into the data folder failed with `error` (an errno): 507 for a full disk, a quota or a
// file-size limit, 503 for the rest (read-only, permission, the folder gone or not a folder): a
// fault of the machine, not a bug (500), and one a worker waits out.
[[noreturn]] void throw_storage_fault(int error, const std::string& what, const std::string& path);

}  // namespace jamflow::http
