#!/usr/bin/env python3
"""How few particle-steps can any bracket search spend, at the cost per run measured here?

Reads results.jsonl (beside this script, or the path given) and, for every (phi0, H, L, seed)
with a (b) row, prices a search that knows in advance where f_c lies (an oracle) at the
particle-steps the new search's runs actually cost at the same forces:

  cell only       the family's preparation + the two runs at (b)'s final bracket ends f_low and
                  f_high, nothing else: no search could prove a bracket of rel_tol with less;
  + first bracket the same plus the two runs of the first bracket [f_est/2, 2 f_est] that every
                  search from the continuum estimate starts with.

Each run is priced at the cheapest answer recorded at that force (a classified run where there
is one, else the full run), over the rows of every method in the file: the runs are
deterministic, so the same force of the same family is the same computation.
The ratio (b)/oracle is the largest b/c any search of this kind can reach.

  python3 docs/records/time-to-answer-2026-12-20c/bound.py [results.jsonl]
"""
import json
import os
import sys

path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "results.jsonl")
rows = {}
for line in open(path):
    r = json.loads(line)
    rows.setdefault((r["phi0"], r["H"], r["L"], r["seed"]), {})[r["method"]] = r


DT = 0.05  # the scenes' time step (bench/time-to-answer's DT)


def preparation_steps(job):
    """As bench/time-to-answer counts it: preparation_particle_steps, or for results from before
    that field, particle_steps minus N x the production steps."""
    if job.get("preparation_particle_steps") is not None:
        return job["preparation_particle_steps"]
    return job["particle_steps"] - round(job["N"] * job["production_time"] / DT)


def after_switch(job):
    return job["particle_steps"] - preparation_steps(job)


def preparation(row):
    return max(preparation_steps(j) for r in row.values() for j in r["jobs_detail"] if j.get("particle_steps"))


total_b = total_cell = total_first = 0
print(f"{'phi0':>5} {'H':>4} {'L':>4} {'seed':>4} | {'(b) steps':>10} | {'cell only':>10} {'b/o':>5} | {'+ first':>10} {'b/o':>5}")
for key in sorted(rows):
    row = rows[key]
    if "b" not in row:
        continue
    b = row["b"]
    cheapest = {}
    for r in row.values():
        for j in r["jobs_detail"]:
            if j["f"] > 0 and j["state"] == "done" and j.get("particle_steps"):
                k = round(j["f"], 12)
                cheapest[k] = min(cheapest.get(k, float("inf")), after_switch(j))
    forced = [j for j in b["jobs_detail"] if j["f"] > 0]
    first = cheapest[round(forced[0]["f"], 12)] + cheapest[round(forced[1]["f"], 12)]
    cell = preparation(row) + cheapest[round(b["f_low"], 12)] + cheapest[round(b["f_high"], 12)]
    steps_b = sum(after_switch(j) for j in b["jobs_detail"]) + preparation({"b": b})
    total_b += steps_b
    total_cell += cell
    total_first += cell + first
    print(f"{key[0]:>5} {key[1]:>4} {key[2]:>4} {key[3]:>4} | {steps_b:>10.3e} | {cell:>10.3e} {steps_b / cell:>5.2f} | "
          f"{cell + first:>10.3e} {steps_b / (cell + first):>5.2f}")
print(f"summed: (b) {total_b:.3e}; oracle, cell only {total_cell:.3e} (b/o {total_b / total_cell:.2f}); "
      f"with the first bracket {total_first:.3e} (b/o {total_b / total_first:.2f})")
