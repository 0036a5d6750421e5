// Hashes for scene identity and checkpoint checksums: XXH3 from Debian's libxxhash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace jamflow {

// XXH3-128 of `text` as 32 lowercase hex digits (high 64 bits first).
std::string hash128_hex(std::string_view text);

// XXH3-64 of a byte range: the checkpoint checksum.
std::uint64_t checksum64(const void* data, std::size_t size);

}  // namespace jamflow
