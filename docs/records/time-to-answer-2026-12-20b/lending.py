#!/usr/bin/env python3
"""Per job, the wall time of the same computation without and with core lending: (c0) and (c)
of results.jsonl here run the same scenes (same force, same particle-steps to the last one:
the kernel is deterministic and its result does not depend on the thread count). Only jobs that
ran while no other job of the search did are compared (after the first bracket, whose two forces
run side by side on one core each), and only rows whose (c0) ran on the idle host (load_mean
below 1.5): the other (c0) rows shared the host with other benches.

    python3 docs/records/time-to-answer-2026-12-20b/lending.py
"""
import json
import os
import statistics

HERE = os.path.dirname(os.path.abspath(__file__))
rows = [json.loads(line) for line in open(os.path.join(HERE, "results.jsonl")) if line.strip()]
key = lambda r: (r["phi0"], r["H"], r["L"], r["seed"])
by = {}
for r in rows:
    by.setdefault(key(r), {})[r["method"]] = r


def alone(r):
    forced = sorted((j for j in r["jobs_detail"] if j["f"] > 0), key=lambda j: j["job_id"])
    return forced[2:]  # the first bracket's two forces ran side by side


ratios = []
for k in sorted(by):
    c0, c = by[k].get("c0"), by[k].get("c")
    if not c0 or not c or c0["load_mean"] >= 1.5:
        continue
    new = {(j["f"], j["particle_steps"]): j for j in alone(c)}
    for j in alone(c0):
        n = new.get((j["f"], j["particle_steps"]))
        if not n or not j["wall_seconds"] or not n["wall_seconds"]:
            continue
        ratios.append(j["wall_seconds"] / n["wall_seconds"])
        print(f"{k} f {j['f']:.4g}: {j['particle_steps']:.3e} particle-steps, {j['wall_seconds']:.0f} s on one core, "
              f"{n['wall_seconds']:.0f} s with the lent core: x{ratios[-1]:.2f}")
if ratios:
    print(f"{len(ratios)} jobs: wall one core / lent core, median {statistics.median(ratios):.2f}, "
          f"range {min(ratios):.2f}-{max(ratios):.2f}")
