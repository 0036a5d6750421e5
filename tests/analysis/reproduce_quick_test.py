#!/usr/bin/env python3
"""The quick reproduction end to end (label slow): scripts/reproduce --quick in a fresh store
inside the build folder, through the real server and worker processes, then checks of what it
answered: every job ran, each H's static pressure fit is the slope-at-phi_c fit with phi_c below
the paper's 0.843 and rising with H (the plates' excluded layer, docs/analysis.md), f_c falls
with H (f_c H is a function of phi0 - phi_c, Eq:scaling_fc), and the page has a verdict in every
claim row.

Usage: reproduce_quick_test.py SOURCE_DIR BUILD_DIR
"""
import json
import os
import shutil
import subprocess
import sys
import time

VERDICTS = ("reproduced", "not reproduced", "undecided", "needs H >= 200", "not measured")


def load(folder, name):
    with open(os.path.join(folder, name), encoding="utf-8") as f:
        return json.load(f)


def main():
    source, build = (os.path.abspath(a) for a in sys.argv[1:3])
    var = os.path.join(build, "reproduce-quick-test")
    shutil.rmtree(var, ignore_errors=True)
    started = time.time()
    run = subprocess.run([os.path.join(source, "scripts", "reproduce"), "--quick", "--procs", "2", "--build", build,
                          "--var", var], env=dict(os.environ, OMP_WAIT_POLICY="PASSIVE"), capture_output=True, text=True)
    print(run.stdout[-3000:])
    assert run.returncode == 0, f"scripts/reproduce --quick exited {run.returncode}: {run.stderr[-3000:]}"
    print(f"scripts/reproduce --quick took {time.time() - started:.0f} s")
    out = os.path.join(var, "reproduction-quick")
    failures = []
    for entry in load(out, "sweeps.json")["sweeps"]:
        counts = load(out, os.path.splitext(entry["file"])[0] + ".sweep.json")["counts"]
        if counts["done"] != counts["total"] or counts["failed"]:
            failures.append(f"{entry['name']}: {counts}")

    pressure = load(out, "10-pressure.pressure.json")
    phi_c = {}
    for series in pressure["series"]:
        fit = series["fit"]
        if not fit["ok"] or fit["model"] != "quadratic":
            failures.append(f"H = {series['H']}: the pressure fit is not the quadratic: {fit}")
            continue
        if not 0.70 < fit["phi_c"] < 0.843:
            failures.append(f"H = {series['H']}: phi_c = {fit['phi_c']} outside (0.70, 0.843)")
        if not fit["B_interval95"]["low"] < fit["B"] < fit["B_interval95"]["high"] or fit["B"] <= 0:
            failures.append(f"H = {series['H']}: B = {fit['B']} not inside its interval or not positive")
        phi_c[series["H"]] = fit["phi_c"]
    if len(phi_c) == 2 and not phi_c[10.0] < phi_c[20.0]:
        failures.append(f"phi_c does not rise with H: {phi_c}")

    fc = {}
    for series in (load(out, "20-fc.fc.json").get("search") or {}).get("series", []):
        if series["state"] in ("converged", "stopped") and series.get("f_c"):
            if not series["ci_low"] < series["f_c"] < series["ci_high"]:
                failures.append(f"f_c of ({series['phi0']}, {series['H']}) outside its interval: {series}")
            fc[(series["phi0"], series["H"])] = series["f_c"]
    for phi0 in (0.85, 0.87):
        if (phi0, 10.0) in fc and (phi0, 20.0) in fc and not fc[(phi0, 20.0)] < fc[(phi0, 10.0)]:
            failures.append(f"f_c does not fall with H at phi0 = {phi0}: {fc}")
    if len(fc) < 2:
        failures.append(f"fewer than 2 f_c series finished: {fc}")

    with open(os.path.join(var, "reproduction-quick.md"), encoding="utf-8") as f:
        page = f.read()
    claims = page.split("## The paper's claims", 1)[1].split("Rules:", 1)[0]
    rows = [line for line in claims.splitlines() if line.startswith("| ") and not line.startswith("| claim")]
    if len(rows) < 8:
        failures.append(f"the page has {len(rows)} claim rows, expected 8 or more")
    for row in rows:
        verdict = row.split(" | ")[3]
        if not verdict.startswith(VERDICTS):
            failures.append(f"a claim row without a verdict: {row[:120]}")
    for failure in failures:
        print("FAIL:", failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
