#!/usr/bin/env python3
"""Run time against error (issue 7): varies one knob at a time on a reference flowing scene near
f_c and a reference jammed scene, and measures each setting's cost and error against a tight
reference run. Prints a table, writes CSV and an SVG of error against cost with the Pareto
front marked.

Usage:
  bench/accuracy/accuracy.py --driver BUILD/bench/accuracy/accuracy_driver [--out DIR] [--jobs 2]
                             [--quick]

The driver (bench/accuracy/accuracy_driver.cpp) runs one scene through the kernel API; it sets
the Verlet skin and dt on the Scene struct directly, so settings the validator refuses (dt
beyond SceneLimits::dt_max) can be measured too.
"""

import argparse
import concurrent.futures
import csv
import json
import math
import os
import subprocess
import sys

# Both scenes belong to one family per seed (L = H = 20, phi0 = 0.85, N = 292). For seed 3 and the
# default protocol f_c lies between 1.5e-4 (jams) and 2e-4 (flows, but jams at dt = 0.0125);
# f = 3e-4 flows and f = 5e-5 jams for every seed. Each setting runs seeds 1..--seeds and is
# compared with the reference seed by seed: near f_c a single trajectory's Q scatters by 10-20%
# from run to run (a round-off change, e.g. another skin, is enough), far more than the standard
# error its own time series reports, so only an ensemble gives an honest statistical error.
# max_time = 2e4 caps the runs that never meet a stop rule (dt >= 0.35 on the jammed scene).
FLOWING = {"phi0": 0.85, "H": 20, "L": 20, "f": 3e-4, "max_time": 2e4}
JAMMED = {"phi0": 0.85, "H": 20, "L": 20, "f": 5e-5, "max_time": 2e4}
DEFAULT = {"dt": 0.05, "skin": 0.3, "rel_tol": 0.02, "prep_time": 200.0}
REFERENCE = {"dt": 0.0125, "skin": 0.3, "rel_tol": 0.005, "prep_time": 200.0}

KNOBS = {
    "dt": [0.0125, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5],
    "skin": [0.1, 0.2, 0.3, 0.5, 0.8],
    "rel_tol": [0.005, 0.01, 0.02, 0.05, 0.1],
    "prep_time": [0.0, 50.0, 100.0, 200.0, 400.0],
}
QUICK_KNOBS = {"dt": [0.05, 0.1], "skin": [0.3], "rel_tol": [0.02], "prep_time": [200.0]}
# Named presets (scene field "accuracy", kernel/include/jamflow/scene.hpp), run through the scene
# document itself so the kernel's own resolution of the preset is what is measured.
PRESETS = {"fast": {"dt": 0.1, "skin": 0.3, "rel_tol": 0.02, "prep_time": 200.0}}
# A flow far above f_c (f = 5-7 f_c, Q ~ 7), with a fixed production of 2000: its run-to-run
# scatter is small, so it resolves the systematic dt error that the noise near f_c hides.
FAR = {"phi0": 0.85, "H": 20, "L": 20, "f": 1e-3, "prep_time": 200, "stop": {"rule": "fixed", "time": 2000}}
FAR_DTS = [0.0125, 0.025, 0.05, 0.1, 0.15, 0.2]


def run_driver(driver, scene, setting, preset=None):
    document = dict(scene)
    if preset is not None:
        document["accuracy"] = preset
        command = [driver, "run", json.dumps(document)]
    elif setting is None:
        command = [driver, "run", json.dumps(document)]
    else:
        document["prep_time"] = setting["prep_time"]
        document["stop"] = {"rule": "steady", "rel_tol": setting["rel_tol"]}
        command = [driver, "run", json.dumps(document), "--dt", repr(setting["dt"]), "--skin", repr(setting["skin"])]
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def restitution(driver, dt):
    out = subprocess.run([driver, "restitution", repr(dt)], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def relative(value, reference):
    if value is None or reference is None or reference == 0:
        return None
    return abs(value - reference) / abs(reference)


def combined_error(err_a, err_b, reference):
    if err_a is None or err_b is None or not reference:
        return None
    return math.hypot(err_a, err_b) / abs(reference)


def fmt(value, digits=3):
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e4):
        return f"{value:.{digits - 1}e}"
    return f"{value:.{digits}g}"


def paired(values, references):
    """Mean over seeds of value - reference (paired by seed), its standard error, and the
    reference mean. Seeds where either is missing are left out."""
    pairs = [(v, r) for v, r in zip(values, references) if v is not None and r is not None]
    if not pairs:
        return None, None, None
    diffs = [v - r for v, r in pairs]
    mean_ref = sum(r for _, r in pairs) / len(pairs)
    mean_diff = sum(diffs) / len(diffs)
    if len(diffs) > 1:
        var = sum((d - mean_diff) ** 2 for d in diffs) / (len(diffs) - 1)
        se = math.sqrt(var / len(diffs))
    else:
        se = None
    return mean_diff, se, mean_ref


def mean(values):
    values = [v for v in values if v is not None]
    return sum(values) / len(values) if values else None


def build_rows(settings, results, seeds, restitutions):
    def runs(label, scene):
        return [results[(label, scene, seed)] for seed in seeds]

    rows = []
    base = {scene: runs("default", scene) for scene in ("flowing", "jammed")}
    refs = {scene: runs("reference", scene) for scene in ("flowing", "jammed")}
    for label, knob, setting in settings:
        row = {"knob": knob, "setting": label, "dt": setting["dt"], "skin": setting["skin"],
               "rel_tol": setting["rel_tol"], "prep_time": setting["prep_time"]}
        wrong_state = 0
        for scene, short in (("flowing", "flow"), ("jammed", "jam")):
            mine, ref = runs(label, scene), refs[scene]
            wrong_state += sum(m["status"] != r["status"] for m, r in zip(mine, ref))
            statuses = [m["status"] for m in mine]
            row[f"{short}_status"] = "/".join(f"{statuses.count(x)}{x[0]}" for x in ("flowing", "jammed", "unstable")
                                              if statuses.count(x))
            for quantity, key in (("Q", "Q"), ("P", "plate_pressure")):
                diff, se, ref_mean = paired([m[key] for m in mine], [r[key] for r in ref])
                row[f"{short}_{quantity}"] = mean([m[key] for m in mine])
                row[f"{short}_d{quantity}"] = None if diff is None or not ref_mean else abs(diff) / abs(ref_mean)
                row[f"{short}_d{quantity}_sigma"] = None if se is None or not ref_mean else se / abs(ref_mean)
            row[f"{short}_force_balance"] = mean([m["force_balance"] for m in mine])
            particle_steps = sum(m["particle_steps"] for m in mine)
            wall = sum(m["wall_seconds"] for m in mine)
            base_steps = sum(m["particle_steps"] for m in base[scene])
            base_wall = sum(m["wall_seconds"] for m in base[scene])
            row[f"{short}_cost"] = particle_steps / base_steps
            row[f"{short}_wall"] = wall / base_wall
            row[f"{short}_wall_per_step"] = (wall / particle_steps) / (base_wall / base_steps)
            row[f"particle_steps_{short}"] = particle_steps
            row[f"wall_seconds_{short}"] = wall
        e = restitutions[setting["dt"]]
        row["restitution"] = e["restitution"]
        row["restitution_error"] = e["relative_error"]
        row["wrong_state_runs"] = wrong_state
        # Within statistical error: every run in the reference's state, and the seed-paired
        # differences of Q and P (flowing) and P (jammed) within two standard errors.
        checks = [(row["flow_dQ"], row["flow_dQ_sigma"]), (row["flow_dP"], row["flow_dP_sigma"]),
                  (row["jam_dP"], row["jam_dP_sigma"])]
        ok = wrong_state == 0 and all(d is not None and s is not None and d <= 2 * s for d, s in checks)
        row["within_error"] = "yes" if ok else "no"
        row["cost"] = (row["particle_steps_flow"] + row["particle_steps_jam"]) / (
            sum(m["particle_steps"] for m in base["flowing"]) + sum(m["particle_steps"] for m in base["jammed"]))
        errors = [row["flow_dQ"], row["flow_dP"], row["jam_dP"]]
        # Runs that end in the wrong state (jam instead of flowing, or unstable) count as error 1.
        row["error"] = 1.0 if wrong_state or any(x is None for x in errors) else max(errors)
        rows.append(row)
    return rows


def pareto(rows):
    """Rows not dominated in (cost, error): nothing is both cheaper and more accurate."""
    valid = [r for r in rows if r["error"] is not None]
    front = []
    for r in valid:
        if not any(o is not r and o["cost"] <= r["cost"] and o["error"] <= r["error"] and
                   (o["cost"] < r["cost"] or o["error"] < r["error"]) for o in valid):
            front.append(r)
    return sorted(front, key=lambda r: r["cost"])


def write_svg(rows, front, path):
    valid = [r for r in rows if r["error"] is not None]
    width, height, margin = 760, 520, 70
    floor = 1e-4
    xs = [math.log10(r["cost"]) for r in valid]
    ys = [math.log10(max(r["error"], floor)) for r in valid]
    x_lo, x_hi = math.floor(min(xs) * 2) / 2, math.ceil(max(xs) * 2) / 2
    y_lo, y_hi = math.floor(min(ys)), math.ceil(max(ys))
    if x_hi == x_lo:
        x_hi += 0.5
    if y_hi == y_lo:
        y_hi += 1

    def px(x):
        return margin + (x - x_lo) / (x_hi - x_lo) * (width - 2 * margin)

    def py(y):
        return height - margin - (y - y_lo) / (y_hi - y_lo) * (height - 2 * margin)

    colours = {"dt": "#1f77b4", "skin": "#2ca02c", "rel_tol": "#d62728", "prep_time": "#9467bd", "preset": "#ff7f0e",
               "default": "#000000"}
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" '
           f'font-size="12">', f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{width / 2}" y="22" text-anchor="middle" font-size="15">jamflow: error against cost '
           '(L = H = 20, one knob at a time)</text>']
    # Axes with decade ticks.
    out.append(f'<rect x="{margin}" y="{margin}" width="{width - 2 * margin}" height="{height - 2 * margin}" '
               'fill="none" stroke="#444"/>')
    tick = x_lo
    while tick <= x_hi + 1e-9:
        out.append(f'<line x1="{px(tick):.1f}" y1="{height - margin}" x2="{px(tick):.1f}" y2="{margin}" '
                   'stroke="#ddd"/>')
        out.append(f'<text x="{px(tick):.1f}" y="{height - margin + 16}" text-anchor="middle">'
                   f'{10 ** tick:.3g}</text>')
        tick += 0.5
    for decade in range(int(y_lo), int(y_hi) + 1):
        out.append(f'<line x1="{margin}" y1="{py(decade):.1f}" x2="{width - margin}" y2="{py(decade):.1f}" '
                   'stroke="#ddd"/>')
        out.append(f'<text x="{margin - 6}" y="{py(decade) + 4:.1f}" text-anchor="end">1e{decade}</text>')
    out.append(f'<text x="{width / 2}" y="{height - 22}" text-anchor="middle">cost: particle-steps of both '
               'scenes / default</text>')
    out.append(f'<text x="18" y="{height / 2}" text-anchor="middle" transform="rotate(-90 18 {height / 2})">'
               'error: max(|dQ|/Q, |dP|/P flowing, |dP|/P jammed)</text>')
    # The Pareto front, then the points.
    points = " ".join(f'{px(math.log10(r["cost"])):.1f},{py(math.log10(max(r["error"], floor))):.1f}' for r in front)
    out.append(f'<polyline points="{points}" fill="none" stroke="#ff7f0e" stroke-width="2" '
               'stroke-dasharray="6,3"/>')
    for r in valid:
        x, y = px(math.log10(r["cost"])), py(math.log10(max(r["error"], floor)))
        colour = colours.get(r["knob"], "#000")
        on_front = any(r is f for f in front)
        out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{6 if on_front else 4}" fill="{colour}" '
                   f'stroke="{"#ff7f0e" if on_front else "none"}" stroke-width="2"/>')
        out.append(f'<text x="{x + 7:.1f}" y="{y - 5:.1f}" font-size="10">{r["setting"]}</text>')
    legend_y = margin + 14
    for knob, colour in colours.items():
        out.append(f'<circle cx="{width - margin - 110}" cy="{legend_y - 4}" r="4" fill="{colour}"/>')
        out.append(f'<text x="{width - margin - 100}" y="{legend_y}">{knob}</text>')
        legend_y += 16
    out.append(f'<line x1="{width - margin - 116}" y1="{legend_y - 4}" x2="{width - margin - 104}" '
               f'y2="{legend_y - 4}" stroke="#ff7f0e" stroke-width="2" stroke-dasharray="6,3"/>')
    out.append(f'<text x="{width - margin - 100}" y="{legend_y}">Pareto front</text>')
    out.append("</svg>")
    with open(path, "w") as handle:
        handle.write("\n".join(out) + "\n")


def print_far(far, seeds, restitutions, out):
    print(f"\nfar from f_c ({json.dumps(FAR)}), seeds 1..{len(seeds)}, against dt = {FAR_DTS[0]} seed by seed:")
    far_rows = []
    base_steps = sum(far[(0.05, seed)]["particle_steps"] for seed in seeds)
    for dt in FAR_DTS:
        mine = [far[(dt, seed)] for seed in seeds]
        ref = [far[(FAR_DTS[0], seed)] for seed in seeds]
        row = {"dt": dt, "status": "/".join(sorted({m["status"] for m in mine})),
               "Q": mean([m["Q"] for m in mine]), "P": mean([m["plate_pressure"] for m in mine]),
               "force_balance": mean([m["force_balance"] for m in mine]),
               "cost": sum(m["particle_steps"] for m in mine) / base_steps,
               "restitution_error": restitutions[dt]["relative_error"] if dt in restitutions else None}
        for quantity, key in (("Q", "Q"), ("P", "plate_pressure")):
            diff, se, ref_mean = paired([m[key] for m in mine], [r[key] for r in ref])
            row[f"d{quantity}"] = diff / ref_mean if diff is not None and ref_mean else None
            row[f"d{quantity}_sigma"] = se / abs(ref_mean) if se is not None and ref_mean else None
        far_rows.append(row)
    far_table = [["dt", "status", "<Q>", "dQ/Q", "+-2sig", "<P>", "dP/P", "+-2sig", "F-bal", "cost", "e err"]]
    for r in far_rows:
        def twice(x):
            return None if x is None else 2 * x
        far_table.append([fmt(r["dt"]), r["status"], fmt(r["Q"], 4), fmt(r["dQ"]), fmt(twice(r["dQ_sigma"])),
                          fmt(r["P"], 4), fmt(r["dP"]), fmt(twice(r["dP_sigma"])), fmt(r["force_balance"]),
                          fmt(r["cost"]), fmt(r["restitution_error"])])
    far_widths = [max(len(line[c]) for line in far_table) for c in range(len(far_table[0]))]
    for line in far_table:
        print("  ".join(cell.ljust(far_widths[c]) for c, cell in enumerate(line)))
    with open(os.path.join(out, "accuracy_far.csv"), "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(far_rows[0].keys()))
        writer.writeheader()
        for r in far_rows:
            writer.writerow(r)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--driver", required=True, help="path of the built accuracy_driver")
    parser.add_argument("--out", default="bench/accuracy/out", help="folder for accuracy.csv and accuracy.svg")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--quick", action="store_true", help="two settings only (a smoke run)")
    parser.add_argument("--seeds", type=int, default=6, help="placements per setting (seeds 1..N)")
    parser.add_argument("--far-only", action="store_true", help="only the far-from-f_c dt table")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    settings = [("default", "default", dict(DEFAULT))]
    for knob, values in (QUICK_KNOBS if args.quick else KNOBS).items():
        for value in values:
            if value == DEFAULT[knob]:
                continue
            setting = dict(DEFAULT)
            setting[knob] = value
            settings.append((f"{knob}={value:g}", knob, setting))
    for name, setting in PRESETS.items():
        settings.append((f"preset {name}", "preset", dict(setting)))

    seeds = list(range(1, args.seeds + 1))
    jobs = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        # The references are the longest runs: start them first.
        for label, setting in [] if args.far_only else [("reference", REFERENCE)] + [(l, s) for l, _, s in settings]:
            preset = label[len("preset "):] if label.startswith("preset ") else None
            for scene_name, scene in (("flowing", FLOWING), ("jammed", JAMMED)):
                for seed in seeds:
                    jobs[(label, scene_name, seed)] = pool.submit(run_driver, args.driver, dict(scene, seed=seed),
                                                                  setting, preset)
        far_jobs = {} if args.quick else {
            (dt, seed): pool.submit(run_driver, args.driver, dict(FAR, seed=seed, dt=dt), None)
            for dt in FAR_DTS for seed in seeds}
        dts = sorted({s["dt"] for _, _, s in settings} | set(FAR_DTS))
        restitution_jobs = {dt: pool.submit(restitution, args.driver, dt) for dt in dts}
        results = {key: job.result() for key, job in jobs.items()}
        far = {key: job.result() for key, job in far_jobs.items()}
        restitutions = {dt: job.result() for dt, job in restitution_jobs.items()}
    if args.far_only:
        print_far(far, seeds, restitutions, args.out)
        return 0

    rows = build_rows(settings, results, seeds, restitutions)
    front = pareto(rows)
    for r in rows:
        r["pareto"] = "yes" if any(r is f for f in front) else "no"

    def totals(label, scene):
        runs = [results[(label, scene, seed)] for seed in seeds]
        return sum(r["particle_steps"] for r in runs), sum(r["wall_seconds"] for r in runs)
    for label in ("reference", "default"):
        for scene in ("flowing", "jammed"):
            runs = [results[(label, scene, seed)] for seed in seeds]
            steps, wall = totals(label, scene)
            print(f"{label} {scene}: status {[r['status'] for r in runs]}, <Q> = {fmt(mean([r['Q'] for r in runs]), 4)}, "
                  f"<P> = {fmt(mean([r['plate_pressure'] for r in runs]), 4)}, {steps} particle-steps, {wall:.1f} s")
    header = ["setting", "flow", "<Q>", "dQ/Q", "+-2sig", "dP/P", "+-2sig", "F-bal", "cost", "wall", "wall/step",
              "jam", "dP/P(jam)", "+-2sig", "cost(jam)", "e err", "ok", "pareto"]
    table = [header]
    for r in rows:
        def twice(x):
            return None if x is None else 2 * x
        table.append([r["setting"], r["flow_status"], fmt(r["flow_Q"], 4), fmt(r["flow_dQ"]), fmt(twice(r["flow_dQ_sigma"])),
                      fmt(r["flow_dP"]), fmt(twice(r["flow_dP_sigma"])), fmt(r["flow_force_balance"]),
                      fmt(r["flow_cost"]), fmt(r["flow_wall"]), fmt(r["flow_wall_per_step"]), r["jam_status"],
                      fmt(r["jam_dP"]), fmt(twice(r["jam_dP_sigma"])), fmt(r["jam_cost"]), fmt(r["restitution_error"]),
                      r["within_error"], r["pareto"]])
    widths = [max(len(line[c]) for line in table) for c in range(len(header))]
    for line in table:
        print("  ".join(cell.ljust(widths[c]) for c, cell in enumerate(line)))

    if far:
        print_far(far, seeds, restitutions, args.out)

    fields = list(rows[0].keys())
    with open(os.path.join(args.out, "accuracy.csv"), "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for r in rows:
            writer.writerow(r)
    with open(os.path.join(args.out, "runs.json"), "w") as handle:
        json.dump([{"setting": k[0], "scene": k[1], "seed": k[2], **v} for k, v in results.items()], handle, indent=1)
    write_svg(rows, front, os.path.join(args.out, "accuracy.svg"))
    print(f"wrote {args.out}/accuracy.csv, {args.out}/accuracy.svg, {args.out}/runs.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
