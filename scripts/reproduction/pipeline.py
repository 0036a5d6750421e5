#!/usr/bin/env python3
"""The reproduction pipeline's HTTP side: submit a set of sweeps, wait for them, fetch every
answer the report needs, and draw the CLI's plots.

Run by scripts/reproduce (which builds the programs and starts the server and the workers);
standard library only. Every step reads its state from the server's store, so running it again
after an interruption continues where the store is: a sweep whose name is already on the server
is not submitted again, and identical scenes are shared by the store anyway.

Usage: pipeline.py submit|wait|fetch --server URL --sweeps DIR --out DIR --jamflow PATH
"""

import argparse
import glob
import json
import math
import os
import subprocess
import sys
import time
import urllib.error
import urllib.request


class ServerError(RuntimeError):
    pass


def request(server, method, path, body=None, timeout=60):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(server + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    token_file = os.environ.get("JAMFLOW_TOKEN_FILE")
    if token_file and method != "GET":
        with open(token_file, encoding="utf-8") as f:
            req.add_header("Authorization", "Bearer " + f.read().strip())
    try:
        with urllib.request.urlopen(req, timeout=timeout) as answer:
            return json.loads(answer.read().decode())
    except urllib.error.HTTPError as error:
        text = error.read().decode(errors="replace")
        raise ServerError(f"{method} {path}: HTTP {error.code}: {text.strip()}") from None
    except urllib.error.URLError as error:
        raise ServerError(f"{method} {path}: {error.reason}") from None


def sweep_files(sweeps_dir):
    """The set's sweep requests, in file-name order: [(file name, request)]."""
    files = sorted(glob.glob(os.path.join(sweeps_dir, "*.json")))
    if not files:
        raise SystemExit(f"reproduce: no sweep files in {sweeps_dir}")
    out = []
    for path in files:
        with open(path, encoding="utf-8") as f:
            out.append((os.path.basename(path), json.load(f)))
    return out


def role_of(sweep_request):
    """What a sweep is for: 'pressure' (only f = 0), 'fc' (an fc_search) or 'flux' (a force grid)."""
    if "fc_search" in sweep_request:
        return "fc"
    forces = sweep_request.get("f")
    if forces is not None and all(f == 0 for f in forces):
        return "pressure"
    return "flux"


def existing_ids(server):
    """name -> id of the sweeps already on the server (the newest of each name)."""
    ids = {}
    for sweep in request(server, "GET", "/v1/sweeps")["sweeps"]:
        ids.setdefault(sweep["name"], sweep["id"])
    return ids


def submit(args):
    ids = existing_ids(args.server)
    index = []
    for file_name, sweep_request in sweep_files(args.sweeps):
        name = sweep_request["name"]
        if name in ids:
            sweep_id, how = ids[name], "already on the server"
        else:
            answer = request(args.server, "POST", "/v1/sweeps", sweep_request)
            sweep_id = answer["id"]
            how = f"submitted: {answer['jobs']} jobs, {answer['reused']} reused"
        print(f"  {file_name:28s} sweep {sweep_id:4d}  {name}  ({how})", flush=True)
        index.append({"file": file_name, "name": name, "id": sweep_id, "role": role_of(sweep_request),
                      "request": sweep_request})
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "sweeps.json"), "w", encoding="utf-8") as f:
        json.dump({"sweeps": index}, f, indent=1)
        f.write("\n")


def load_index(out_dir):
    with open(os.path.join(out_dir, "sweeps.json"), encoding="utf-8") as f:
        return json.load(f)["sweeps"]


def sweep_finished(server, entry):
    sweep = request(server, "GET", f"/v1/sweeps/{entry['id']}")
    counts = sweep["counts"]
    live = counts["queued"] + counts["running"]
    if entry["role"] == "fc":
        search = request(server, "GET", f"/v1/sweeps/{entry['id']}/fc").get("search") or {}
        return search.get("state") != "running" and live == 0, sweep, search.get("state")
    return live == 0, sweep, None


def wait(args):
    index = load_index(args.out)
    started = time.time()
    last_line = 0.0
    while True:
        states = [sweep_finished(args.server, entry) for entry in index]
        if all(done for done, _, _ in states):
            break
        if time.time() - last_line >= args.interval:
            last_line = time.time()
            total_done = sum(s["counts"]["done"] + s["counts"]["failed"] for _, s, _ in states)
            total = sum(s["counts"]["total"] for _, s, _ in states)
            steps = sum(s.get("particle_steps_done") or 0 for _, s, _ in states)
            live = [f"{e['name']} {s['counts']['done']}/{s['counts']['total']}" + (f" ({st})" if st else "")
                    for e, (d, s, st) in zip(index, states) if not d]
            print(f"  [{time.strftime('%H:%M:%S')} +{int(time.time() - started)} s] jobs {total_done}/{total}, "
                  f"{steps:.3g} particle-steps; waiting on: {'; '.join(live)}", flush=True)
        time.sleep(2)
    print(f"  every sweep has ended (+{int(time.time() - started)} s)", flush=True)


def write_json(path, value):
    with open(path, "w", encoding="utf-8") as f:
        json.dump(value, f, indent=1, sort_keys=True)
        f.write("\n")


def pressure_sweep_id(index):
    """The set's pressure sweep (f = 0 only): every collapse takes phi_c from its fits."""
    return next((entry["id"] for entry in index if entry["role"] == "pressure"), None)


def slug(entry):
    return os.path.splitext(entry["file"])[0]


def fetch(args):
    """Every answer behind the report, into the record folder: <file>.<endpoint>.json, the main
    Q collapse with phi_c per H and with phi_c_inf, the slip of every flowing grid run, f_c at
    Q_th/4, and the costs."""
    index = load_index(args.out)
    endpoints = {"pressure": ("pressure",), "fc": ("fc", "flux"), "flux": ("flux",)}
    for entry in index:
        base = os.path.join(args.out, slug(entry))
        sid = entry["id"]
        write_json(base + ".sweep.json", request(args.server, "GET", f"/v1/sweeps/{sid}"))
        write_json(base + ".jobs.json", request(args.server, "GET", f"/v1/sweeps/{sid}/jobs"))
        for endpoint in endpoints[entry["role"]]:
            write_json(f"{base}.{endpoint}.json", request(args.server, "GET", f"/v1/sweeps/{sid}/{endpoint}"))
        if entry["role"] == "pressure":  # whether each FIRE relaxation met max |F| < 1e-9
            relaxed = []
            for job in load_json(base + ".jobs.json")["jobs"]:
                result = request(args.server, "GET", f"/v1/jobs/{job['job_id']}").get("result") or {}
                if "relaxed" in result:
                    relaxed.append({"job_id": job["job_id"], "H": job["H"], "phi0": result["phi0"], "seed": job["seed"],
                                    **{k: result["relaxed"].get(k) for k in ("converged", "iterations", "max_force",
                                                                             "plate_pressure", "virial_pressure")}})
            write_json(base + ".relaxed.json", {"jobs": relaxed})
    pressure_id = pressure_sweep_id(index)
    phi_c_inf = None
    if pressure_id is not None:
        finite = request(args.server, "GET", f"/v1/sweeps/{pressure_id}/pressure").get("finite_size") or {}
        phi_c_inf = finite.get("phi_c_inf") if finite.get("ok") else None
    # The Q collapse (Eq:scaling) over the Q(f) grids' points (full steady rule; a search's runs
    # may stop early by the classify rule, their Q is not a steady one): the first grid, the others joined.
    ids = [e["id"] for e in index if e["role"] == "flux"]
    if pressure_id is not None and ids:
        joined = f"&with={','.join(str(i) for i in ids[1:])}" if len(ids) > 1 else ""
        queries = {"collapse-per-H": f"pressure_sweep={pressure_id}&phi_c_per_H=true"}
        if phi_c_inf is not None:
            queries["collapse-phi-c-inf"] = f"phi_c={phi_c_inf:.6f}"
        for suffix, query in queries.items():
            path = f"/v1/sweeps/{ids[0]}/collapse?{query}{joined}"
            try:
                answer = request(args.server, "GET", path)
            except ServerError as error:
                answer = {"unavailable": str(error)}
            answer["request_path"] = path
            write_json(os.path.join(args.out, f"main.{suffix}.json"), answer)
    profiles(args, index)
    thresholds(args, index)
    costs(args, index)
    plots(args, index, phi_c_inf)


def slip_summary(result):
    """Slip and layer of one flowing run's u(z) (bins of width H/round(H), about d0).

    U_M is the mean u of the central fifth (the plug); u1 is the mean u of the two bins next to
    the plates (the first layer of mobile disks: plate disks sit at z = +-H/2, a mobile disk's
    centre is at least 0.85 d0 from them) over U_M, u2 the same for the second bins; slip is the
    velocity at the plates' line extrapolated linearly from the first two bin centres (0.5 and 1.5
    bins away), (1.5 u1 - 0.5 u2), over U_M: about 0 for Eq:u's no-slip parabola at any layer
    width, 1 for a plug sliding on the plates. The sheared layer is the number of bins per side
    with u < 0.95 U_M, averaged over both sides."""
    z = result["velocity_profile"]["z"]
    u = result["velocity_profile"]["u"]
    n = len(u)
    if n < 10:
        return None
    centre = u[2 * n // 5: 3 * n // 5 + 1]
    U_M = sum(centre) / len(centre)
    if U_M <= 0:
        return None
    half = n // 2
    layer = [sum(1 for x in side if x < 0.95 * U_M) for side in (u[:half], u[n - half:])]
    u1, u2 = 0.5 * (u[0] + u[-1]) / U_M, 0.5 * (u[1] + u[-2]) / U_M
    return {"U_M": U_M, "slip": 1.5 * u1 - 0.5 * u2, "u1_over_U_M": u1, "u2_over_U_M": u2,
            "u3_over_U_M": 0.5 * (u[2] + u[-3]) / U_M, "sheared_bins_per_side": 0.5 * (layer[0] + layer[1]),
            "bin_width": z[1] - z[0], "z": z, "u": u}


def profiles(args, index):
    """Slip against f/f_c: every flowing run of the Q(f) grids, summarised by slip_summary."""
    found = []
    for entry in index:
        if entry["role"] != "flux":
            continue
        for job in load_json(os.path.join(args.out, f"{slug(entry)}.jobs.json"))["jobs"]:
            if job["state"] != "done" or job["f"] <= 0:
                continue
            result = request(args.server, "GET", f"/v1/jobs/{job['job_id']}").get("result") or {}
            if result.get("status") not in ("flowing", "unsettled") or result.get("Q", 0) <= result.get("Q_threshold", 0):
                continue
            summary = slip_summary(result)
            if summary:
                found.append(dict(summary, job_id=job["job_id"], phi0=job["phi0"], H=job["H"], f=job["f"],
                                  seed=job["seed"], status=result["status"], Q=result["Q"], Q_err=result.get("Q_err"),
                                  Q_threshold=result["Q_threshold"], stop_reason=result.get("stop_reason")))
    write_json(os.path.join(args.out, "profiles.json"), {"profiles": found})


def side_at(sample, Q_th, factor):
    """A run's side of factor x Q_th: True (above), False (below) or None (its Q does not say).
    Below Q_th is below 4 Q_th; a jammed run is below every threshold. Against Q_th/4 a run above
    Q_th stays above, and a run below Q_th whose Q lies between Q_th/4 and Q_th is above when the
    full steady rule settled that Q and says nothing when the classify rule stopped it. Against
    4 Q_th a run above Q_th is above when its Q exceeds 4 Q_th: the settled Q, or for a classified
    run the mean Q over its production window at the classify stop (that rule stops on the side of
    Q_th, so this Q is the best the run has, not a steady one)."""
    above = sample["side"] == "above"
    Q = 0.0 if sample.get("status") == "jammed" else (sample.get("Q") or 0.0)
    threshold = factor * Q_th
    if factor < 1:
        if above or Q <= threshold:
            return above
        return None if sample.get("classified") else True
    return above and Q > threshold


THRESHOLD_FACTORS = (("Q_th/4", 0.25), ("4 Q_th", 4.0))


def thresholds(args, index):
    """The paper's claim that f_c does not change at a smaller Q_th, and the same check at a larger
    one: each search's runs refitted by bench/f50_estimate (the /fc estimator) with their side of
    Q_th, of Q_th/4 and of 4 Q_th. A run's side of the other thresholds: below Q_th is below
    4 Q_th and a jammed run is below all; against Q_th/4 a run above Q_th stays above, and one
    below Q_th with its Q between Q_th/4 and Q_th is above when the full steady rule settled that
    Q, left out (and counted) when the classify rule stopped it; against 4 Q_th a run above Q_th is
    above when its Q exceeds 4 Q_th (for a classified run, its mean Q at the classify stop)."""
    estimator = os.path.join(args.build, "bench", "f50_estimate")
    rows = []
    for entry in index:
        if entry["role"] != "fc":
            continue
        fc = load_json(os.path.join(args.out, f"{slug(entry)}.fc.json"))
        for series in (fc.get("search") or {}).get("series", []):
            Q_th = 1e-4 * series["H"] ** 2
            runs = {"Q_th": []}
            row = {"sweep": entry["name"], "phi0": series["phi0"], "H": series["H"], "api": {
                k: series.get(k) for k in ("f_c", "ci_low", "ci_high", "w", "runs", "state")},
                "changed_side": {}, "left_out": {}}
            for name, _ in THRESHOLD_FACTORS:
                runs[name], row["changed_side"][name], row["left_out"][name] = [], 0, 0
            for sample in series.get("samples", []):
                if sample.get("side") is None:
                    continue
                above = sample["side"] == "above"
                runs["Q_th"].append((sample["f"], sample["seed"], above))
                for name, factor in THRESHOLD_FACTORS:
                    side = side_at(sample, Q_th, factor)
                    if side is None:
                        row["left_out"][name] += 1
                        continue
                    runs[name].append((sample["f"], sample["seed"], side))
                    row["changed_side"][name] += side != above
            for name, sides in runs.items():
                if not sides or not os.path.exists(estimator):
                    row[name] = None
                    continue
                text = "".join(f"{f!r} {seed} {1 if flows else 0}\n" for f, seed, flows in sides)
                out = subprocess.run([estimator], input=text, capture_output=True, text=True)
                row[name] = json.loads(out.stdout) if out.returncode == 0 else {"error": out.stderr.strip()}
            rows.append(row)
    write_json(os.path.join(args.out, "thresholds.json"), {"rule":
                                                           " ".join(thresholds.__doc__.split()), "series": rows})


def costs(args, index):
    """What each finished job cost, for the page's cost table and scripts/reproduction/estimate.py:
    N, H, L, f, the simulated times, MD steps, particle-steps and this job's own rate."""
    rows = {}
    for entry in index:
        jobs = load_json(os.path.join(args.out, f"{slug(entry)}.jobs.json"))["jobs"]
        for job in jobs:
            if job["state"] != "done" or job["job_id"] in rows:
                continue
            result = request(args.server, "GET", f"/v1/jobs/{job['job_id']}").get("result") or {}
            scene = result.get("scene", {})
            rows[job["job_id"]] = {
                "job_id": job["job_id"], "sweep": entry["name"], "role": entry["role"], "phi0": job["phi0"],
                "H": job["H"], "L": scene.get("L"), "f": job["f"], "N": result.get("N"), "status": result.get("status"),
                "stop_reason": result.get("stop_reason"), "production_time": result.get("production_time"),
                "sim_time": result.get("sim_time"), "steps": result.get("steps"),
                "particle_steps": result.get("particle_steps"), "wall_seconds": result.get("wall_seconds"),
                "particle_steps_per_s": result.get("particle_steps_per_s"),
                "cpu": (result.get("provenance") or {}).get("cpu") or pipeline_host_cpu()}
    write_json(os.path.join(args.out, "costs.json"), {"jobs": sorted(rows.values(), key=lambda r: r["job_id"])})


def pipeline_host_cpu():
    """The CPU of the machine this pipeline runs on (results do not record theirs): scripts/reproduce
    runs its workers on this machine, so its rates come from this CPU."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as lines:
            fields = dict(line.split(":", 1) for line in lines if ":" in line and line.split(":", 1)[0].strip()
                          in ("model name", "cpu family", "model"))
    except OSError:
        return None
    named = {k.strip(): v.strip() for k, v in fields.items()}
    return (f"{named.get('model name', 'unknown')} (family {named.get('cpu family', '?')} model {named.get('model', '?')}), "
            "this pipeline's host")


def load_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def plots(args, index, phi_c):
    """The CLI's SVG plots the page shows, into --plots; each command is recorded in plots.json (in
    --out) so the page can quote it."""
    env = dict(os.environ, JAMFLOW_SERVER=args.server)
    commands = []

    def draw(name, arguments):
        svg = os.path.join(args.plots, name)
        command = [args.jamflow, "plot"] + arguments + ["-o", svg]
        result = subprocess.run(command, env=env, capture_output=True, text=True)
        shown = " ".join(["jamflow"] + command[1:]).replace(args.plots + "/", "")
        commands.append({"file": name, "command": shown, "ok": result.returncode == 0,
                         "error": result.stderr.strip() if result.returncode else None})
        if result.returncode != 0:
            print(f"  (no plot {name}: {result.stderr.strip()})", flush=True)

    pressure_id = pressure_sweep_id(index)
    for entry in index:
        if entry["role"] == "pressure":
            draw(f"{slug(entry)}-pressure.svg", [str(entry["id"]), "pressure"])
        elif entry["role"] == "flux":
            draw(f"{slug(entry)}-profile.svg", [str(entry["id"]), "profile", "--max-jobs", "8",
                                                "--H", f"{max(entry['request']['H']):g}"])
    fc_ids = [e["id"] for e in index if e["role"] == "fc"]
    flux_ids = [e["id"] for e in index if e["role"] == "flux"]
    if pressure_id is not None and (fc_ids or flux_ids):
        main_id = (fc_ids or flux_ids)[0]
        others = [str(i) for i in fc_ids + flux_ids if i != main_id]
        source = ["--pressure-sweep", str(pressure_id)] + (["--with", ",".join(others)] if others else [])
        draw("main-collapse-per-H.svg", [str(main_id), "collapse"] + source + ["--phi-c-per-H"])
    write_json(os.path.join(args.out, "plots.json"), {"plots": commands})


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=["submit", "wait", "fetch"])
    parser.add_argument("--server", required=True)
    parser.add_argument("--sweeps", required=True)
    parser.add_argument("--out", required=True, help="folder of the fetched answers (the record)")
    parser.add_argument("--plots", help="folder of the page's SVG plots (default: --out)")
    parser.add_argument("--jamflow", default="build/client/jamflow")
    parser.add_argument("--build", default="build", help="build folder (bench/f50_estimate refits f_c at Q_th/4)")
    parser.add_argument("--interval", type=float, default=30.0, help="seconds between progress lines")
    args = parser.parse_args()
    args.server = args.server.rstrip("/")
    args.plots = args.plots or args.out
    os.makedirs(args.plots, exist_ok=True)
    try:
        {"submit": submit, "wait": wait, "fetch": fetch}[args.step](args)
    except ServerError as error:
        print(f"reproduce: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
