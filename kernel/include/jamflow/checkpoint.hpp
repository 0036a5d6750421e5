// The checkpoint format: a framed, versioned, checksummed byte stream.
//
// Layout: 8-byte magic "JFCKPT01", u32 format version (3; 2 had an unbounded sample series), u32 physics version (the
// k_physics_version of the build that wrote it), u64 payload size, the payload, and the XXH3-64
// checksum of the payload. Numbers are stored in the machine's byte order (little endian on
// every platform we build for), doubles bit for bit. Format 1 (before physics versions) had no
// physics version and an FNV-1a checksum; it is refused like any other version.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace jamflow {

inline constexpr std::uint32_t k_checkpoint_version = 3;

class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Appends values to a payload.
class CheckpointWriter {
 public:
  template <class T> void field(const T& value) {
    if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      const auto* bytes = reinterpret_cast<const unsigned char*>(&value);
      m_payload.insert(m_payload.end(), bytes, bytes + sizeof(T));
    } else if constexpr (std::is_same_v<T, std::string>) {
      field(static_cast<std::uint64_t>(value.size()));
      m_payload.insert(m_payload.end(), value.begin(), value.end());
    } else {  // std::vector of arithmetic
      field(static_cast<std::uint64_t>(value.size()));
      const auto* bytes = reinterpret_cast<const unsigned char*>(value.data());
      m_payload.insert(m_payload.end(), bytes, bytes + value.size() * sizeof(typename T::value_type));
    }
  }
  // The framed checkpoint.
  std::vector<unsigned char> finish() const;

 private:
  std::vector<unsigned char> m_payload;
};

// Reads values back from a framed checkpoint; every read is bounds-checked.
class CheckpointReader {
 public:
  // Verifies magic, format version, physics version (it must be this build's
  // k_physics_version: another physics cannot continue the state), size and checksum; throws
  // CheckpointError naming the defect.
  explicit CheckpointReader(const std::vector<unsigned char>& framed);

  template <class T> void field(T& value) {
    if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      take(&value, sizeof(T));
    } else if constexpr (std::is_same_v<T, std::string>) {
      value.resize(length(1));
      take(value.data(), value.size());
    } else {
      value.resize(length(sizeof(typename T::value_type)));
      take(value.data(), value.size() * sizeof(typename T::value_type));
    }
  }
  bool at_end() const { return m_offset == m_payload_end; }

 private:
  std::size_t length(std::size_t element_size);
  void take(void* out, std::size_t size);
  const std::vector<unsigned char>& m_bytes;
  std::size_t m_offset = 0;
  std::size_t m_payload_end = 0;
};

}  // namespace jamflow
