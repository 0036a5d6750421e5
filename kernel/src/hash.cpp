// XXH3 digests (xxhash.h, libxxhash-dev).
#include "jamflow/hash.hpp"

#include <xxhash.h>

#include <new>

namespace jamflow {

namespace {

// 32 lowercase hex digits, high 64 bits first.
std::string hex_of(const XXH128_hash_t& digest) {
  static constexpr char k_digits[] = "0123456789abcdef";
  std::string out;
  out.reserve(32);
  for (const XXH64_hash_t lane : {digest.high64, digest.low64}) {
    for (int shift = 60; shift >= 0; shift -= 4) out.push_back(k_digits[(lane >> shift) & 0xf]);
  }
  return out;
}

}  // namespace

std::string hash128_hex(std::string_view text) { return hex_of(XXH3_128bits(text.data(), text.size())); }

struct Hash128Stream::State {
  std::unique_ptr<XXH3_state_t, XXH_errorcode (*)(XXH3_state_t*)> xxh{XXH3_createState(), &XXH3_freeState};
};

Hash128Stream::Hash128Stream() : m_state(std::make_unique<State>()) {
  if (!m_state->xxh || XXH3_128bits_reset(m_state->xxh.get()) != XXH_OK) throw std::bad_alloc();
}

Hash128Stream::~Hash128Stream() = default;

void Hash128Stream::update(const char* data, std::size_t size) { XXH3_128bits_update(m_state->xxh.get(), data, size); }

std::string Hash128Stream::hex() const { return hex_of(XXH3_128bits_digest(m_state->xxh.get())); }

std::uint64_t checksum64(const void* data, std::size_t size) { return XXH3_64bits(data, size); }

}  // namespace jamflow
