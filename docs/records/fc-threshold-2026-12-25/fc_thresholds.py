#!/usr/bin/env python3
"""f_c by the paper's threshold rule at Q_th/4, Q_th and 4 Q_th (Q_th = 1e-4 H^2) from the stored
/flux answers of docs/records/reproduction-2026-12-19/ (no new runs).

A point's Q: 0 for a jammed run (the jammed rule fired), else its window mean. A classified run
(stop_reason classified) knows only its side of Q_th: it counts where that side implies the side
of the other threshold (above Q_th is above Q_th/4, below Q_th is below 4 Q_th) and is left out
otherwise. Unstable runs are left out. Same crossing rule as analysis::threshold_crossing: f_c is
the smallest f with Q > threshold, f_low the largest f < f_c with Q <= threshold.
Usage: python3 docs/records/fc-threshold-2026-12-25/fc_thresholds.py > docs/records/fc-threshold-2026-12-25/fc_thresholds.csv
"""
import csv
import json
import pathlib
import sys
from collections import defaultdict

root = pathlib.Path(__file__).resolve().parents[3] / "docs" / "records" / "reproduction-2026-12-19"
series = defaultdict(list)  # (source, phi0, H) -> points
for path in sorted(root.glob("*.flux.json")):
    for s in json.loads(path.read_text())["series"]:
        for p in s["points"]:
            if p["status"] == "unstable":
                continue
            series[(path.name.replace(".flux.json", ""), s["phi0"], s["H"])].append(p)


def crossing(points, q_th, factor):
    threshold = factor * q_th
    usable = []
    for p in points:
        q = 0.0 if p["status"] == "jammed" else p["Q"]
        if p["stop_reason"] == "classified":
            above = p["status"] == "flowing"
            if above and factor <= 1.0:
                usable.append((p["f"], float("inf")))
            elif not above and factor >= 1.0:
                usable.append((p["f"], 0.0))
            continue
        usable.append((p["f"], q))
    usable.sort()
    above = [f for f, q in usable if q > threshold]
    if not usable:
        return "empty", None, None, 0
    if not above:
        return "all_below", None, None, len(usable)
    f_c = min(above)
    below = [f for f, q in usable if f < f_c and q <= threshold]
    return ("bracketed" if below else "all_above"), f_c, (max(below) if below else None), len(usable)


out = csv.writer(sys.stdout)
out.writerow(["sweep", "phi0", "H", "Q_th", "factor", "state", "f_c", "f_low", "points", "same_bracket_as_Q_th"])
for (name, phi0, H), points in sorted(series.items()):
    q_th = 1e-4 * H * H
    reference = crossing(points, q_th, 1.0)
    for factor in (0.25, 1.0, 4.0):
        state, f_c, f_low, n = crossing(points, q_th, factor)
        out.writerow([name, phi0, H, q_th, factor, state, f_c, f_low, n, (state, f_c, f_low) == reference[:3]])
