// Streamed state uploads: temporary file, cap, hash, rename (see state_upload.hpp).
#include "state_upload.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <utility>

#include "guarded_listener.hpp"
#include "jamflow/hash.hpp"
#include "jamflow/http/request_error.hpp"

namespace jamflow::http {

namespace {

constexpr const char* k_content_hash_header = "X-Content-Hash";

}  // namespace

void throw_storage_fault(int error, const std::string& what, const std::string& path) {
  const bool full = error == ENOSPC || error == EDQUOT || error == EFBIG;
  throw RequestError(full ? 507 : 503, std::nullopt,
                     what + " " + path + ": " + std::strerror(error) + "; the server's data folder " +
                         common::folder_of(path) +
                         (full ? " is full: free space there and retry"
                               : " cannot take states now (read-only, no permission, or gone): fix it and retry"));
}

ReceivedState::ReceivedState(std::string target) : m_target(std::move(target)) {
  std::string name = m_target + ".upload.XXXXXX";
  m_fd = common::FileDescriptor(::mkostemp(name.data(), O_CLOEXEC));
  if (!m_fd.valid()) throw_storage_fault(errno, "cannot create a temporary file beside", m_target);
  m_temporary = std::move(name);
}

ReceivedState::ReceivedState(ReceivedState&& other) noexcept
    : m_target(std::move(other.m_target)), m_temporary(std::move(other.m_temporary)), m_fd(std::move(other.m_fd)),
      m_installed(std::exchange(other.m_installed, true)), m_bytes(other.m_bytes),
      m_content_hash(std::move(other.m_content_hash)) {}

ReceivedState::~ReceivedState() {
  m_fd.close();  // before the unlink
  if (!m_installed && !m_temporary.empty()) ::unlink(m_temporary.c_str());
}

int ReceivedState::append(const char* data, std::size_t size) {
  return common::write_all(m_fd.get(), std::string_view(data, size));
}

void ReceivedState::finish(std::size_t bytes, std::string content_hash) {
  // On disk before it is renamed into place: a crash leaves the old state or the whole new one.
  if (::fsync(m_fd.get()) != 0) throw_storage_fault(errno, "cannot fsync", m_temporary);
  if (const int error = m_fd.close(); error != 0) throw_storage_fault(error, "cannot close", m_temporary);
  m_bytes = bytes;
  m_content_hash = std::move(content_hash);
}

void ReceivedState::install() {
  if (::rename(m_temporary.c_str(), m_target.c_str()) != 0) throw_storage_fault(errno, "cannot rename onto", m_target);
  m_installed = true;
  common::sync_folder_of(m_target);  // the rename itself on disk; best effort
}

ReceivedState receive_state(const httplib::Request& req, const httplib::ContentReader& reader,
                            const std::string& target, std::size_t max_bytes) {
  const std::string expected = req.get_header_value(k_content_hash_header);
  if (expected.empty()) {
    throw RequestError(400, k_content_hash_header, "an upload needs the header X-Content-Hash (hash128 hex)");
  }
  const std::string cap = "a state is at most " + std::to_string(max_bytes) + " bytes";
  if (req.has_header("Content-Length")) {
    // cpp-httplib would read and drop a body over its payload maximum; refuse it unread.
    const std::string text = req.get_header_value("Content-Length");
    std::uint64_t declared = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), declared);
    if (ec == std::errc::result_out_of_range || (ec == std::errc() && declared > max_bytes)) {
      throw RequestError(413, "Content-Length", cap + ", this one declares " + text);
    }
  }
  ReceivedState state(target);
  Hash128Stream hash;
  std::size_t received = 0;
  bool too_big = false;
  int write_error = 0;
  const bool whole = reader([&](const char* data, std::size_t size) {
    received += size;
    if (received > max_bytes) {
      too_big = true;
      return false;
    }
    hash.update(data, size);
    write_error = state.append(data, size);
    return write_error == 0;
  });
  if (too_big) throw RequestError(413, std::nullopt, cap + "; the body passed that and was cut off");
  if (write_error != 0) throw_storage_fault(write_error, "cannot write", state.m_temporary);
  if (!whole) {
    if (request_deadline_passed()) {
      throw RequestError(408, std::nullopt,
                         "the state arrived too slowly: " + std::to_string(received) +
                             " bytes within the request deadline and its allowance for large bodies");
    }
    throw RequestError(400, std::nullopt,
                       "the body ended before it was complete (" + std::to_string(received) + " bytes)");
  }
  const std::string actual = hash.hex();
  if (actual != expected) {
    throw RequestError(422, k_content_hash_header,
                       "the body's content hash is " + actual + ", not " + expected + " (damaged in transit)");
  }
  state.finish(received, actual);
  return state;
}

}  // namespace jamflow::http
