// Hashes for scene identity and checkpoint checksums: XXH3 from Debian's libxxhash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace jamflow {

// XXH3-128 of `text` as 32 lowercase hex digits (high 64 bits first).
std::string hash128_hex(std::string_view text);

// XXH3-128 over bytes that arrive in pieces (an upload): hex() is hash128_hex of them all.
// Throws std::bad_alloc when xxhash cannot allocate its state.
class Hash128Stream {
 public:
  Hash128Stream();
  ~Hash128Stream();
  Hash128Stream(const Hash128Stream&) = delete;
  Hash128Stream& operator=(const Hash128Stream&) = delete;
  void update(const char* data, std::size_t size);
  std::string hex() const;

 private:
  struct State;
  std::unique_ptr<State> m_state;
};

// XXH3-64 of a byte range: the checkpoint checksum.
std::uint64_t checksum64(const void* data, std::size_t size);

}  // namespace jamflow
