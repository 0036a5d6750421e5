#!/usr/bin/env python3
"""The answered runs of bench/f50-real's reference design in its store, as CSV (one per run),
and their f_50 under the /fc estimator (build/bench/f50_estimate): for a design still running.

    runs_from_store.py VAR/jamflow.db [BUILD] > runs.csv
"""
import csv
import json
import math
import sqlite3
import subprocess
import sys


def main():
    db, build = sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else "build"
    rows = sqlite3.connect(db).execute(
        "SELECT j.id, j.scene_json, r.result_json FROM jobs j JOIN results r ON r.job_id = j.id ORDER BY j.id")
    runs = []
    for job_id, scene_json, result_json in rows:
        scene, result = json.loads(scene_json), json.loads(result_json)
        if scene["f"] <= 0 or result.get("status") in (None, "unstable"):
            continue
        Q = 0.0 if result["status"] == "jammed" else result["Q"]
        steady = result.get("stop_reason") == "steady" and result["status"] in ("flowing", "below_threshold")
        runs.append({"job": job_id, "f": scene["f"], "seed": scene["seed"], "flows": int(Q > result["Q_threshold"]),
                     "status": result["status"], "stop_reason": result["stop_reason"], "Q": result["Q"],
                     "Q_over_Q_th": result["Q"] / result["Q_threshold"] if steady and result["Q"] > 0 else "",
                     "production_time": result["production_time"], "particle_steps": result["particle_steps"]})
    out = csv.DictWriter(sys.stdout, fieldnames=list(runs[0]))
    out.writeheader()
    out.writerows(runs)
    text = "".join(f"{r['f']!r} {r['seed']} {r['flows']}" + (f" {r['Q_over_Q_th']!r}" if r["Q_over_Q_th"] != "" else "")
                   + "\n" for r in runs)
    estimate = subprocess.run([f"{build}/bench/f50_estimate"], input=text, capture_output=True, text=True)
    print(f"# {len(runs)} runs, {sum(r['particle_steps'] for r in runs):.4g} particle-steps; "
          f"f50_estimate: {estimate.stdout.strip() or estimate.stderr.strip()}", file=sys.stderr)


if __name__ == "__main__":
    main()
