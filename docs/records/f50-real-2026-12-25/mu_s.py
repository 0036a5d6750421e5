#!/usr/bin/env python3
"""mu_s from Eq:fc at the reference f_50: python3 mu_s.py var/f50-real/jamflow.db > mu_s.txt"""
import json, math, sqlite3, statistics, sys

db = sqlite3.connect(f"file:{sys.argv[1]}?mode=ro", uri=True)
rows = db.execute("select r.result_json from results r join sweep_jobs s on s.job_id = r.job_id "
                  "join sweeps w on w.id = s.sweep_id where w.name like 'f50-reference%'").fetchall()
Pi, phi = [], []
for (text,) in rows:
    r = json.loads(text)
    Pi.append(r["relaxed"]["plate_pressure"])
    phi.append(r["phi0"])
m, se, ph = statistics.mean(Pi), statistics.stdev(Pi) / math.sqrt(len(Pi)), statistics.mean(phi)
print(f"# static Pi (relaxed.plate_pressure) of the {len(Pi)} reference packings, phi0 (realised) mean {ph:.5f}")
print(f"Pi_mean {m:.6g}  standard_error {se:.2g}  sd {statistics.stdev(Pi):.2g}")
print("# mu_s = f rho_s phi0 H / (2 Pi) (Eq:fc), rho_s = 4/pi, H = 50, at the reference f_50 and its 95 % ends")
with open(sys.argv[2] if len(sys.argv) > 2 else "results.jsonl") as f:
    reference = [json.loads(line) for line in f if '"reference"' in line][-1]["estimate"]
for name in ("f_c", "ci_low", "ci_high"):
    f = reference[name]
    print(f"{name} {f:.6g} mu_s {f * (4 / math.pi) * ph * 50 / (2 * m):.4f}")
