// Non-cryptographic hashes for scene identity and checkpoint checksums.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace jamflow {

// FNV-1a, 64 bits, continuing from `state` (start with k_fnv_offset).
inline constexpr std::uint64_t k_fnv_offset = 0xcbf29ce484222325ULL;
std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t state = k_fnv_offset);

// 128 bits as 32 lowercase hex digits: two FNV-1a lanes with different offsets, each
// finished with a 64-bit avalanche mix so that nearby inputs differ in every digit.
std::string hash128_hex(std::string_view text);

}  // namespace jamflow
