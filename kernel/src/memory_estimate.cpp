// The memory estimate of a scene and its limit.
#include "jamflow/memory_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "jamflow/scene.hpp"

namespace jamflow {

namespace {
// What the estimate counts per disk, in bytes (kernel/include/jamflow/state.hpp, neighbor_list.hpp).
constexpr double k_state_bytes = 9 * 8;             // x, z, vx, vz, fx, fz, radius, mass, inv_mass
constexpr double k_list_bytes = 2 * 8 + 8 * 4 + 8;  // references, order/cell/member/count columns, permute scratch
constexpr double k_pairs_per_disk = 8;              // candidate pairs within 2 r + skin, an upper bound for disks
constexpr double k_pair_bytes = 3 * 4 + 4 + 8 + 2 * 8 + 4;  // first, second, two slots, contact, forces, block list
constexpr double k_checkpoint_bytes = 2 * 11 * 8;           // payload and framed copy of 11 columns
constexpr double k_bytes_per_disk = k_state_bytes + k_list_bytes + k_pairs_per_disk * k_pair_bytes + k_checkpoint_bytes;
constexpr double k_bytes_per_cell = 8;   // cell start + the fill copy of a sorting rebuild
constexpr double k_profile_chunks = 66;  // 64 complete chunks, the chunk in progress, the window
constexpr double k_bytes_per_bin = 7 * 8;
// The bounded sample series (Simulation's cap) plus code and buffers.
constexpr double k_fixed_bytes = 32.0 * 1024 * 1024;

// Rounded up; huge products (a scene is validated field by field first) saturate.
std::int64_t bytes(double x) {
  constexpr double k_saturate = 4.0e18;
  return x < k_saturate ? static_cast<std::int64_t>(std::ceil(x)) : static_cast<std::int64_t>(k_saturate);
}
}  // namespace

MemoryEstimate estimate_memory(const Scene& scene) {
  // The first growth stage has the smallest disks (60% of their diameters), so the finest grid.
  const double reach = 0.6 * std::max(1.0, scene.size_ratio) + scene.neighbor_skin;
  const double cells_x = std::max(1.0, std::floor(scene.L / reach));
  const double cells_z = std::max(1.0, std::floor((scene.H + 2.0 * reach) / reach));
  MemoryEstimate estimate;
  estimate.cell_grid = bytes(cells_x * cells_z * k_bytes_per_cell);
  estimate.disks = bytes(static_cast<double>(particle_count(scene)) * k_bytes_per_disk);
  estimate.profiles = bytes(std::max(4.0, std::round(scene.H)) * k_bytes_per_bin * k_profile_chunks);
  estimate.fixed = bytes(k_fixed_bytes);
  return estimate;
}

std::string format_bytes(std::int64_t bytes) {
  char text[32];
  const auto x = static_cast<double>(bytes);
  if (x >= 1024.0 * 1024 * 1024) {
    std::snprintf(text, sizeof text, "%.3g GiB", x / (1024.0 * 1024 * 1024));
  } else {
    std::snprintf(text, sizeof text, "%.3g MiB", x / (1024.0 * 1024));
  }
  return text;
}

void check_memory(const Scene& scene) {
  const MemoryEstimate estimate = estimate_memory(scene);
  if (estimate.total() <= k_scene_memory_limit) return;
  // Name the field whose term is largest: the grid grows with L x H, the disks with phi0 L H.
  const bool grid = estimate.cell_grid >= estimate.disks;
  throw SceneError("L", "the scene needs about " + format_bytes(estimate.total()) +
                            " of memory (cell grid of L x H = " + std::to_string(scene.L) + " x " +
                            std::to_string(static_cast<long long>(std::llround(scene.H))) + ": " +
                            format_bytes(estimate.cell_grid) + ", " + std::to_string(particle_count(scene)) +
                            " disks: " + format_bytes(estimate.disks) + "), more than the limit of " +
                            format_bytes(k_scene_memory_limit) + "; lower " + (grid ? "L or H" : "L, H or phi0"));
}

}  // namespace jamflow
