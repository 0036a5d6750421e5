// Energies over the contact loop.
#include "jamflow/forces.hpp"

namespace jamflow {

double elastic_energy(const State& state, const VerletList& list, const LinearSpringDashpot& law) {
  double energy = 0.0;
  for_each_contact(
      state, list,
      [&](std::uint32_t, std::uint32_t, double, double, double r, double contact) { energy += law.energy(r - contact); },
      [&](std::uint32_t, long, bool, double, double, double r, double contact) { energy += law.energy(r - contact); });
  return energy;
}

}  // namespace jamflow
