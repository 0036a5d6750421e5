// FNV-1a and a 128-bit hex digest built from it.
#include "jamflow/hash.hpp"

#include <array>

namespace jamflow {

std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t state) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    state ^= bytes[i];
    state *= 0x100000001b3ULL;
  }
  return state;
}

namespace {
// splitmix64's finaliser (Steele, Lea, Flood 2014): a bijective avalanche mix.
std::uint64_t avalanche(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}
}  // namespace

std::string hash128_hex(std::string_view text) {
  const std::array<std::uint64_t, 2> lanes = {
      avalanche(fnv1a64(text.data(), text.size())),
      avalanche(fnv1a64(text.data(), text.size(), 0x84222325cbf29ce4ULL) ^ text.size())};
  static constexpr char k_digits[] = "0123456789abcdef";
  std::string out;
  out.reserve(32);
  for (std::uint64_t lane : lanes) {
    for (int shift = 60; shift >= 0; shift -= 4) out.push_back(k_digits[(lane >> shift) & 0xf]);
  }
  return out;
}

}  // namespace jamflow
