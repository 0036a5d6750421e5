// The physics version: which physics this build of the kernel computes.
//
// Part of every scene's identity (canonical_text, scene_hash, family_hash), of every
// checkpoint's header and of every result's provenance. Bump it in the same commit as any
// change that can move a result beyond round-off: the contact law, the integrator, the
// protocol (placement, growth stages, FIRE tolerances, preparation), sampling, averaging
// windows, stop rules, or what a result reports. A change that only reorders sums (another
// vectorisation, another thread split) keeps it. Bumping it makes the store compute every
// scene again rather than reuse an older version's result, and makes workers refuse the
// older version's checkpoints. tests/kernel/physics_guard_test.cpp fails when the kernel's
// output on its reference scenes changes beyond round-off without a bump here.
//
// History: 1 = the physics of commit f05c1d8 (the first versioned one).
//          2 = the production series is kept in at most 2^14 stored samples (pairs averaged
//              when full): a run longer than that may stop at another time and report another
//              Q_err than under 1. Shorter runs give results bit-identical to version 1.
//              The steady rule's force balance closes to stop.balance_tol (default 1e-2)
//              instead of rel_tol (default 2e-2): steady runs may stop later.
//          3 = the z-profiles and the virial pressure are sampled on every 4th sample of
//              production by default (Scene::profile_every), not on every one. Trajectories,
//              stop decisions and every other number of a result are bit-identical to
//              version 2; the profiles and virial_pressure are means over a quarter of the
//              samples (profile_every 1 gives version 2's to round-off).
#pragma once

namespace jamflow {

inline constexpr int k_physics_version = 3;

}  // namespace jamflow
