// Checkpoint framing: the header, the payload and its checksum.
#include "jamflow/checkpoint.hpp"

#include <cstring>

#include "jamflow/hash.hpp"
#include "jamflow/physics_version.hpp"

namespace jamflow {

namespace {
constexpr char k_magic[8] = {'J', 'F', 'C', 'K', 'P', 'T', '0', '1'};
constexpr std::size_t k_physics_offset = sizeof(k_magic) + sizeof(std::uint32_t);
constexpr std::size_t k_size_offset = k_physics_offset + sizeof(std::uint32_t);
constexpr std::size_t k_header = k_size_offset + sizeof(std::uint64_t);
constexpr std::size_t k_trailer = sizeof(std::uint64_t);

template <class T> T load(const std::vector<unsigned char>& bytes, std::size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

}  // namespace

std::vector<unsigned char> CheckpointWriter::finish() const {
  const std::uint32_t version = k_checkpoint_version;
  const auto physics = static_cast<std::uint32_t>(k_physics_version);
  const auto size = static_cast<std::uint64_t>(m_payload.size());
  const std::uint64_t checksum = checksum64(m_payload.data(), m_payload.size());
  std::vector<unsigned char> out(k_header + m_payload.size() + k_trailer);
  unsigned char* cursor = out.data();
  std::memcpy(cursor, k_magic, sizeof(k_magic));
  cursor += sizeof(k_magic);
  std::memcpy(cursor, &version, sizeof(version));
  cursor += sizeof(version);
  std::memcpy(cursor, &physics, sizeof(physics));
  cursor += sizeof(physics);
  std::memcpy(cursor, &size, sizeof(size));
  cursor += sizeof(size);
  if (!m_payload.empty()) std::memcpy(cursor, m_payload.data(), m_payload.size());
  cursor += m_payload.size();
  std::memcpy(cursor, &checksum, sizeof(checksum));
  return out;
}

CheckpointReader::CheckpointReader(const std::vector<unsigned char>& framed) : m_bytes(framed) {
  if (framed.size() < k_header + k_trailer || std::memcmp(framed.data(), k_magic, sizeof(k_magic)) != 0) {
    throw CheckpointError("not a jamflow checkpoint (bad magic or too short)");
  }
  const auto version = load<std::uint32_t>(framed, sizeof(k_magic));
  if (version == 1) {
    throw CheckpointError("checkpoint format version 1 was written before physics versions existed; this build "
                          "(physics version " +
                          std::to_string(k_physics_version) +
                          ") cannot tell which physics made it and does not resume it");
  }
  if (version != k_checkpoint_version) {
    throw CheckpointError("checkpoint format version " + std::to_string(version) +
                          " is not supported (this build reads version " + std::to_string(k_checkpoint_version) + ")");
  }
  const auto physics = load<std::uint32_t>(framed, k_physics_offset);
  if (physics != static_cast<std::uint32_t>(k_physics_version)) {
    throw CheckpointError("checkpoint was written by physics version " + std::to_string(physics) +
                          "; this build computes physics version " + std::to_string(k_physics_version) +
                          " and cannot resume it");
  }
  const auto size = load<std::uint64_t>(framed, k_size_offset);
  if (size != framed.size() - k_header - k_trailer) {
    throw CheckpointError("checkpoint is truncated or padded: payload says " + std::to_string(size) +
                          " bytes, file holds " + std::to_string(framed.size() - k_header - k_trailer));
  }
  const auto stored = load<std::uint64_t>(framed, k_header + size);
  if (stored != checksum64(framed.data() + k_header, size)) {
    throw CheckpointError("checkpoint checksum mismatch: the file is damaged");
  }
  m_offset = k_header;
  m_payload_end = k_header + size;
}

std::size_t CheckpointReader::length(std::size_t element_size) {
  std::uint64_t count = 0;
  take(&count, sizeof(count));
  if (element_size == 0 || count > (m_payload_end - m_offset) / element_size) {
    throw CheckpointError("checkpoint field length runs past the end of the payload");
  }
  return static_cast<std::size_t>(count);
}

void CheckpointReader::take(void* out, std::size_t size) {
  if (size > m_payload_end - m_offset) throw CheckpointError("checkpoint payload ends early");
  if (size > 0) std::memcpy(out, m_bytes.data() + m_offset, size);
  m_offset += size;
}

}  // namespace jamflow
