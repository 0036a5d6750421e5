#!/usr/bin/env python3
"""Estimates what a set of sweeps costs, in particle-steps and core-hours, from the costs that a
finished reproduction run measured (costs.json, written by pipeline.py fetch).

The model, stated so it can be checked against the next run:
- N = round-to-even(8 L H phi0 / (pi (1 + s^2))), the kernel's rule;
- a job's particle-steps = N x (prep_time + production time)/dt, with prep_time = 10 H unless the
  sweep sets it (FIRE relaxation is left out: it is a few percent of a flowing job);
- the production time of a job grows with H as a power law fitted (least squares in log-log)
  over the measured run's finished jobs of the same role (f = 0 pressure jobs apart from forced
  jobs), capped by the sweep's max_time (default 1e5);
- an f_c search costs, per (phi0, H), the mean number of jobs per series the measured searches
  needed, each at the forced-job production time;
- core-hours at the measured run's median particle-steps per second of one core (the CPU named).

Usage: estimate.py --costs docs/reproduction/costs.json SWEEP_DIR [--markdown] [--rate R]
"""

import argparse
import glob
import json
import math
import os
import statistics


def n_disks(phi0, H, L, s):
    n = round(8 * L * H * phi0 / (math.pi * (1 + s * s)))
    return n + (n % 2)


def power_law(points):
    """Least squares of ln y = a + b ln x over (x, y) with x, y > 0: (a, b); b = 0 with one x."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x > 0 and y > 0]
    if not pts:
        return None
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    b = 0.0 if sxx == 0 else sum((x - mx) * (y - my) for x, y in pts) / sxx
    return my - b * mx, b


def forces_of(request):
    if "f" in request:
        return list(request["f"])
    if "f_range" in request:
        return [None] * int(request["f_range"]["count"])
    return None  # an f_c search


class EstimateError(Exception):
    """The measured run cannot calibrate the estimate (says what is missing)."""


def estimate(costs_path, sweeps_dir, markdown=False, rate=None):
    """The estimate's lines (a table and its calibration), or EstimateError."""
    with open(costs_path, encoding="utf-8") as f:
        jobs = [j for j in json.load(f)["jobs"] if j.get("production_time") and j.get("particle_steps")]
    if not jobs:
        raise EstimateError("no finished jobs with costs in " + costs_path)
    forced = [j for j in jobs if j["f"] > 0]
    if not forced:
        raise EstimateError(f"no finished job with f > 0 in {costs_path}: the production time of forced jobs "
                            "cannot be fitted yet")
    pressure = [j for j in jobs if j["f"] == 0]
    law_forced = power_law([(j["H"], j["production_time"]) for j in forced])
    law_pressure = power_law([(j["H"], j["production_time"]) for j in pressure]) or law_forced
    rates = [j["particle_steps_per_s"] for j in jobs if j.get("particle_steps_per_s")]
    measured_rate = statistics.median(rates)
    rate = rate or measured_rate
    cpus = sorted({j.get("cpu") or "unknown CPU" for j in jobs})
    series_jobs = {}
    for j in forced:
        if j["role"] == "fc":
            series_jobs.setdefault((j["sweep"], j["phi0"], j["H"]), set()).add(j["job_id"])
    jobs_per_series = statistics.fmean(len(v) for v in series_jobs.values()) if series_jobs else 8.0
    Hs = sorted({j["H"] for j in jobs})

    def production_time(H, law, cap):
        a, b = law
        return min(cap, math.exp(a + b * math.log(H)))

    rows = []
    total_steps = 0.0
    for path in sorted(glob.glob(os.path.join(sweeps_dir, "*.json"))):
        with open(path, encoding="utf-8") as f:
            req = json.load(f)
        d = req.get("defaults", {})
        L, s = d.get("L", 200), d.get("size_ratio", 1.4)
        dt = d.get("dt", 0.1 if d.get("accuracy") == "fast" else 0.05)
        cap = d.get("max_time", 1e5)
        seeds = len(req.get("seeds", [1]))
        forces = forces_of(req)
        steps = 0.0
        count = 0
        for phi0 in req["phi0"]:
            for H in req["H"]:
                N = n_disks(phi0, H, L, s)
                prep = d.get("prep_time", 10 * H)
                if forces is None:
                    per_series = jobs_per_series
                    steps += seeds * N * (prep + production_time(H, law_pressure, cap)) / dt  # its f = 0 job
                    steps += seeds * per_series * N * (prep + production_time(H, law_forced, cap)) / dt
                    count += seeds * (1 + per_series)
                else:
                    for f in forces:
                        law = law_pressure if f == 0 else law_forced
                        steps += seeds * N * (prep + production_time(H, law, cap)) / dt
                        count += seeds
        total_steps += steps
        rows.append((os.path.basename(path), req.get("name", ""), count, steps, steps / rate / 3600))
    a, b = law_forced
    lines = []
    if markdown:
        lines.append("| sweep file | name | jobs | particle-steps | core-hours |")
        lines.append("|---|---|---|---|---|")
        for r in rows:
            lines.append(f"| `{r[0]}` | {r[1]} | {r[2]:.0f} | {r[3]:.2e} | {r[4]:.1f} |")
        lines.append(f"| all | | {sum(r[2] for r in rows):.0f} | {total_steps:.2e} | {total_steps / rate / 3600:.1f} |")
    else:
        for r in rows:
            lines.append(f"{r[0]:28s} {r[2]:8.0f} jobs {r[3]:10.2e} particle-steps {r[4]:8.1f} core-hours")
        lines.append(f"{'all':28s} {sum(r[2] for r in rows):8.0f} jobs {total_steps:10.2e} particle-steps "
                     f"{total_steps / rate / 3600:8.1f} core-hours")
    lines.append("")
    lines.append(f"Calibration: {len(jobs)} finished jobs of {costs_path} (H = {', '.join(f'{h:g}' for h in Hs)}); "
                 f"forced production time ~ {math.exp(a):.3g} H^{b:.2f}; {jobs_per_series:.1f} jobs per f_c series; "
                 f"median measured rate {measured_rate:.3g} particle-steps/s per job ({', '.join(cpus)}); core-hours at "
                 f"{rate:.3g} particle-steps/s per core. Extrapolating the "
                 "power law far beyond the measured H is the estimate's weakest step: near f_c the relaxation "
                 "time grows faster than any fixed power (critical slowing down), so read these as lower bounds.")
    return lines


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--costs", required=True)
    parser.add_argument("sweeps")
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--rate", type=float, help="particle-steps per second of one core to cost with, instead of "
                        "the measured run's median (which a loaded machine drags down)")
    args = parser.parse_args()
    try:
        print("\n".join(estimate(args.costs, args.sweeps, args.markdown, args.rate)))
    except EstimateError as error:
        raise SystemExit(f"estimate: {error}")


if __name__ == "__main__":
    main()
