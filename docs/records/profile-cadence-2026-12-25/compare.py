#!/usr/bin/env python3
"""What sampling the profiles on every k-th sample costs: the same scenes and seeds through
jamflow-worker with "profile_every": 1 (OLD, every sample) and with the default (NEW, every
4th), which run the same trajectory.

Per scene and profile (u, phi, sigma_xz, sigma_zz) and for virial_pressure it prints:
  identical  whether Q, Q_err, plate_pressure, steps, stop_reason and status agree bit for bit;
  spread     the seed-to-seed standard deviation of OLD's value, averaged over bins (RMS);
  diff       the RMS over seeds and bins of NEW - OLD;
  cost       sqrt(1 + diff^2 / spread^2): how much wider NEW's error over seeds is than OLD's
             (NEW's samples are a subset of OLD's, so Var(NEW) = Var(OLD) + Var(NEW - OLD)).
With V2_WORKER (a build of physics version 2, which sampled every sample), it also prints the
largest difference between its profiles and OLD's, which should be round-off.

    compare.py WORKER OUT_DIR [SEEDS [V2_WORKER]]
"""
import json
import math
import os
import subprocess
import sys

SCENES = {
    # the kernel test's steady flow (tests/kernel/simulation_test.cpp, SteadyFlow)
    "fast-H20": {"phi0": 0.85, "H": 20, "L": 20, "f": 1e-3, "stop": {"rule": "fixed", "time": 4000}},
    # near jamming: (0.85, 50, 50) at 1.5 f_50 (f_50 = 4.0e-5, docs/time-to-answer.md)
    "near-fc-H50": {"phi0": 0.85, "H": 50, "L": 50, "f": 6e-5, "stop": {"rule": "fixed", "time": 1000}},
}
PROFILES = [("u", "velocity_profile", "u"), ("phi", "packing_profile", "phi"),
            ("sigma_xz", "stress_profile", "sigma_xz"), ("sigma_zz", "stress_profile", "sigma_zz")]
SAME = ["Q", "Q_err", "plate_pressure", "steps", "stop_reason", "status"]


def run(worker, scene, path):
    """The result of scene through worker, cached at path."""
    if not os.path.exists(path):
        scene_path = path + ".scene.json"
        with open(scene_path, "w") as f:
            json.dump(scene, f)
        env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE")
        subprocess.run([worker, "run", scene_path, "--out", path], check=True, env=env, capture_output=True)
    with open(path) as f:
        return json.load(f)


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


def main():
    worker, out = sys.argv[1:3]
    seeds = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    v2 = sys.argv[4] if len(sys.argv) > 4 else None
    os.makedirs(out, exist_ok=True)
    print(f"{'scene':<12} {'quantity':<16} {'identical':<9} {'spread':>10} {'diff':>10} {'cost':>6}")
    for name, scene in SCENES.items():
        pairs = []
        for seed in range(1, seeds + 1):
            s = dict(scene, seed=seed)
            pairs.append((run(worker, dict(s, profile_every=1), os.path.join(out, f"{name}-{seed}-every.json")),
                          run(worker, s, os.path.join(out, f"{name}-{seed}-default.json"))))
            if v2:
                version2 = run(v2, s, os.path.join(out, f"{name}-{seed}-v2.json"))
                worst = max(abs(a - b) / max(1e-300, max(abs(x) for x in pairs[-1][0][g][c]))
                            for _, g, c in PROFILES for a, b in zip(version2[g][c], pairs[-1][0][g][c]))
                print(f"{name} seed {seed}: version 2 against profile_every 1, largest profile difference "
                      f"{worst:.1e} of the profile's largest value")
        identical = all(a[k] == b[k] for a, b in pairs for k in SAME)
        columns = [(label, lambda r, g=group, c=col: r[g][c]) for label, group, col in PROFILES]
        columns.append(("virial_pressure", lambda r: [r["virial_pressure"]]))
        for label, get in columns:
            olds = [get(a) for a, _ in pairs]
            diffs = [nb - ob for a, b in pairs for ob, nb in zip(get(a), get(b))]
            bins = len(olds[0])
            means = [sum(o[k] for o in olds) / seeds for k in range(bins)]
            spread = rms([math.sqrt(sum((o[k] - means[k]) ** 2 for o in olds) / (seeds - 1)) for k in range(bins)])
            diff = rms(diffs)
            cost = math.sqrt(1.0 + (diff / spread) ** 2) if spread > 0 else float("nan")
            print(f"{name:<12} {label:<16} {str(identical):<9} {spread:10.3e} {diff:10.3e} {cost:6.3f}")


if __name__ == "__main__":
    main()
