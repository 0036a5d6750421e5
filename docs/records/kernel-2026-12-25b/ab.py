#!/usr/bin/env python3
"""A/B of two kernel_driver binaries, alternating, best of ROUNDS per (size, threads, policy)."""
import json, os, subprocess, sys
old, new, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
# Run from the repository root: the states are bench/vs-lammps's.
states = {"100x100": ("build/vs-lammps/state-100x100.data", 0.05 / 100, 1500),
          "200x400": ("build/vs-lammps/state-200x400.data", 0.05 / 400, 300)}
for size, (data, f, steps) in states.items():
    for threads, policy in ((1, None), (2, "PASSIVE"), (2, None)):
        env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
        if policy: env["OMP_WAIT_POLICY"] = policy
        best = {old: 0.0, new: 0.0}
        Q = {}
        for _ in range(rounds):
            for b in (old, new):
                r = json.loads(subprocess.run([b, "run", data, repr(f), str(steps), str(threads)], env=env,
                                              capture_output=True, text=True, check=True).stdout)
                best[b] = max(best[b], r["particle_steps_per_s"]); Q[b] = r["Q"]
        print(f"{size} threads {threads} policy {policy or 'default'}: old {best[old]:.4g} new {best[new]:.4g} "
              f"new/old {best[new] / best[old]:.3f}; Q old {Q[old]} new {Q[new]}", flush=True)
