// XXH3 digests (xxhash.h, libxxhash-dev).
#include "jamflow/hash.hpp"

#include <xxhash.h>

namespace jamflow {

std::string hash128_hex(std::string_view text) {
  const XXH128_hash_t digest = XXH3_128bits(text.data(), text.size());
  static constexpr char k_digits[] = "0123456789abcdef";
  std::string out;
  out.reserve(32);
  for (const XXH64_hash_t lane : {digest.high64, digest.low64}) {
    for (int shift = 60; shift >= 0; shift -= 4) out.push_back(k_digits[(lane >> shift) & 0xf]);
  }
  return out;
}

std::uint64_t checksum64(const void* data, std::size_t size) { return XXH3_64bits(data, size); }

}  // namespace jamflow
