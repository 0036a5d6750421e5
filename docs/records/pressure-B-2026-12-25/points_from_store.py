#!/usr/bin/env python3
"""One CSV row per static pressure job of a sweep (by name) in a jamflow store, read-only:
python3 points_from_store.py var/reproduction.db "pressure-B/near phi_c" > points-near-L100.csv"""
import csv
import json
import sqlite3
import sys

db = sqlite3.connect(f"file:{sys.argv[1]}?mode=ro", uri=True)
rows = db.execute("select r.result_json from results r join sweep_jobs s on s.job_id = r.job_id "
                  "join sweeps w on w.id = s.sweep_id where w.name = ? order by r.job_id", (sys.argv[2],)).fetchall()
out = csv.writer(sys.stdout)
out.writerow(["H", "phi0", "seed", "N", "L", "P_plate", "P_virial", "converged"])
for (text,) in rows:
    r = json.loads(text)
    relaxed = r["relaxed"]
    out.writerow([r["scene"]["H"], r["phi0"], r["scene"]["seed"], r["N"], r["scene"]["L"], relaxed["plate_pressure"],
                  relaxed["virial_pressure"], relaxed["converged"]])
