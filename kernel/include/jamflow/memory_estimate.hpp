// How much memory a scene's simulation needs, estimated from its fields before anything is
// allocated, and the limit a scene must stay under.
#pragma once

#include <cstdint>
#include <string>

namespace jamflow {

struct Scene;

// Bytes, by what holds them (upper estimates of kernel/src: state, neighbor_list, simulation,
// checkpoint). The sample series is bounded (Simulation::k_max_stored_samples), so max_time
// does not appear.
struct MemoryEstimate {
  // The neighbour list's cell grid: cells of the smallest reach (the first growth stage's
  // largest diameter plus the skin) over L x (H + margins), 8 bytes each (cell starts and a
  // fill copy while sorting).
  std::int64_t cell_grid = 0;
  // Per disk: the state's nine columns, the list's reference, order and cell columns, its
  // pairs (up to k_pairs_per_disk each with indices, contact distance and pair forces) and a
  // checkpoint's two copies of the state while it is written.
  std::int64_t disks = 0;
  // z-profiles: 7 columns per bin (one per d0 of H), for every averaging chunk.
  std::int64_t profiles = 0;
  // The bounded sample series and what every run needs besides (code, buffers): a constant.
  std::int64_t fixed = 0;
  std::int64_t total() const { return cell_grid + disks + profiles + fixed; }
};

// Scenes needing more than this are refused (SceneError naming the field whose term is the
// largest). 2 GiB: a dense channel of 2.5 million disks (e.g. H = 400, L = 8000 at phi0 = 0.85)
// fits; the paper's largest channels (H = 400) need a few tens of MB.
inline constexpr std::int64_t k_scene_memory_limit = std::int64_t{2} << 30;

MemoryEstimate estimate_memory(const Scene& scene);

// Throws SceneError when estimate_memory(scene).total() exceeds k_scene_memory_limit; the
// message gives the estimate and its parts and says what to lower.
void check_memory(const Scene& scene);

std::string format_bytes(std::int64_t bytes);

}  // namespace jamflow
