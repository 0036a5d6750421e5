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
    """Every answer behind the report, committed beside it: <file>.<endpoint>.json."""
    index = load_index(args.out)
    for entry in index:
        base = os.path.join(args.out, slug(entry))
        sid = entry["id"]
        write_json(base + ".sweep.json", request(args.server, "GET", f"/v1/sweeps/{sid}"))
        write_json(base + ".jobs.json", request(args.server, "GET", f"/v1/sweeps/{sid}/jobs"))
        for endpoint in ("flux", "fc", "pressure"):
            write_json(f"{base}.{endpoint}.json", request(args.server, "GET", f"/v1/sweeps/{sid}/{endpoint}"))
    pressure_id = pressure_sweep_id(index)
    phi_c = None
    if pressure_id is not None:
        combined = request(args.server, "GET", f"/v1/sweeps/{pressure_id}/pressure")["combined"]["fit"]
        phi_c = combined["phi_c"] if combined.get("ok") else None
    for entry in index:
        if entry["role"] == "pressure" or pressure_id is None:
            continue
        base = os.path.join(args.out, slug(entry))
        sid = entry["id"]
        # With one common phi_c (the combined fit of every H) and with each H's own phi_c.
        for suffix, query in (("collapse", ""), ("collapse-per-H", "&phi_c_per_H=true")):
            try:
                answer = request(args.server, "GET", f"/v1/sweeps/{sid}/collapse?pressure_sweep={pressure_id}{query}")
            except ServerError as error:
                answer = {"unavailable": str(error)}
            write_json(f"{base}.{suffix}.json", answer)
        # The model's no-slip boundary (Eq:BC) and the plates' measured slip as the boundary
        # condition (docs/continuum.md: at small H the plates slip, and the no-slip fit fails).
        for suffix, query in (("continuum", ""), ("continuum-slip", "?slip=measured")):
            try:
                write_json(f"{base}.{suffix}.json", request(args.server, "GET", f"/v1/sweeps/{sid}/continuum{query}"))
            except ServerError as error:
                write_json(f"{base}.{suffix}.json", {"unavailable": str(error)})
    # The page's main collapse: the first f_c search with every Q(f) grid joined (?with=), so the
    # f_c rows and the flux rows of every H are in one pair of tables.
    fc_ids = [e["id"] for e in index if e["role"] == "fc"]
    flux_ids = [e["id"] for e in index if e["role"] == "flux"]
    if pressure_id is not None and (fc_ids or flux_ids):
        main_id = (fc_ids or flux_ids)[0]
        others = [i for i in flux_ids if i != main_id]
        joined = f"&with={','.join(str(i) for i in others)}" if others else ""
        for suffix, query in (("collapse", ""), ("collapse-per-H", "&phi_c_per_H=true")):
            path = f"/v1/sweeps/{main_id}/collapse?pressure_sweep={pressure_id}{joined}{query}"
            try:
                answer = request(args.server, "GET", path)
            except ServerError as error:
                answer = {"unavailable": str(error)}
            answer["request_path"] = path
            write_json(os.path.join(args.out, f"main.{suffix}.json"), answer)
        try:
            write_json(os.path.join(args.out, "main.continuum.json"),
                       request(args.server, "GET", f"/v1/sweeps/{main_id}/continuum"))
        except ServerError as error:
            write_json(os.path.join(args.out, "main.continuum.json"), {"unavailable": str(error)})
    profiles(args, index)
    costs(args, index)
    plots(args, index, phi_c)


def profile_summary(result):
    """U_M, slip and plug half-width of one result's u(z) (bins of width H/round(H)).

    The plug is the central region where u stays within 1% of U_M (u is flat there, Eq:u);
    the slip is the mean u of the two bins next to the plates over U_M (0 for no slip)."""
    z = result["velocity_profile"]["z"]
    u = result["velocity_profile"]["u"]
    if len(u) < 4:
        return None
    centre = len(u) // 2
    U_M = max(u)
    if U_M <= 0:
        return None
    plug = [zi for zi, ui in zip(z, u) if ui >= 0.99 * U_M]
    H = result["scene"]["H"]
    plug_half_width = 0.5 * (max(plug) - min(plug)) if plug else 0.0
    slip = 0.5 * (u[0] + u[-1]) / U_M
    return {"U_M": U_M, "slip_fraction": slip, "plug_half_width_over_H": plug_half_width / H,
            "u_centre": u[centre], "eq_u_rms": eq_u_rms(z, u, U_M, H, plug_half_width, 0.0),
            "eq_u_rms_with_slip": eq_u_rms(z, u, U_M, H, plug_half_width, slip)}


def eq_u_rms(z, u, U_M, H, plug_half_width, slip):
    """rms over the sheared layers of (u - u_model)/U_M for the paper's Eq:u with the measured plug:
    u_model = U_M (1 - zeta^2), zeta = (|z| - H/2 + l)/l, l = H/2 - plug half-width; with slip > 0
    the layers run from slip U_M at the plates instead of 0 (u_model = U_M (slip + (1 - slip)(1 - zeta^2)))."""
    layer = H / 2 - plug_half_width
    if layer <= 0:
        return None
    residuals = []
    for zi, ui in zip(z, u):
        zeta = (abs(zi) - H / 2 + layer) / layer
        if zeta <= 0:
            continue
        model = U_M * (slip + (1 - slip) * (1 - zeta * zeta))
        residuals.append((ui - model) / U_M)
    return math.sqrt(sum(r * r for r in residuals) / len(residuals)) if residuals else None


def profiles(args, index):
    """The velocity profile just above f_c at every H of the first f_c search (the page plots
    the largest; the table gives plug width and slip against H): the flowing end (f_high) of
    each converged bracket, fetched whole from /v1/jobs/{id}."""
    found = []
    for entry in index:
        if entry["role"] != "fc":
            continue
        fc = load_json(os.path.join(args.out, f"{slug(entry)}.fc.json"))
        flux = load_json(os.path.join(args.out, f"{slug(entry)}.flux.json"))
        for series in fc["series"]:
            if series.get("f_high") is None:
                continue
            points = next((s["points"] for s in flux["series"] if s["phi0"] == series["phi0"] and s["H"] == series["H"]), [])
            point = next((p for p in points if p["f"] == series["f_high"]), None)
            if point is None:
                continue
            job = request(args.server, "GET", f"/v1/jobs/{point['job_id']}")
            summary = profile_summary(job["result"]) if job.get("result") else None
            if summary:
                write_json(os.path.join(args.out, f"job-{point['job_id']}.json"), job)
                found.append(dict(summary, phi0=series["phi0"], H=series["H"], f=point["f"],
                                  f_over_fc=point["f"] / series["f_c"] if series.get("f_c") else None,
                                  job_id=point["job_id"]))
        break
    write_json(os.path.join(args.out, "profile.json"), {"profiles": found})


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
    """The CLI's SVG plots; each command is recorded in plots.json so the page can quote it."""
    env = dict(os.environ, JAMFLOW_SERVER=args.server)
    commands = []

    def draw(name, arguments):
        svg = os.path.join(args.out, name)
        command = [args.jamflow, "plot"] + arguments + ["-o", svg]
        result = subprocess.run(command, env=env, capture_output=True, text=True)
        shown = " ".join(["jamflow"] + command[1:]).replace(args.out + "/", "")
        commands.append({"file": name, "command": shown, "ok": result.returncode == 0,
                         "error": result.stderr.strip() if result.returncode else None})
        if result.returncode != 0:
            print(f"  (no plot {name}: {result.stderr.strip()})", flush=True)

    for entry in index:
        kinds = {"pressure": ["pressure"], "fc": ["fc", "flux", "continuum"],
                 "flux": ["flux", "continuum"]}[entry["role"]]
        for kind in kinds:
            draw(f"{slug(entry)}-{kind}.svg", [str(entry["id"]), kind])
        if entry["role"] == "flux":
            draw(f"{slug(entry)}-profile.svg", [str(entry["id"]), "profile", "--max-jobs", "8",
                                                "--H", f"{max(entry['request']['H']):g}"])
    # The main collapse (the first f_c search with every Q(f) grid joined), common and per-H phi_c.
    pressure_id = pressure_sweep_id(index)
    fc_ids = [e["id"] for e in index if e["role"] == "fc"]
    flux_ids = [e["id"] for e in index if e["role"] == "flux"]
    if pressure_id is not None and (fc_ids or flux_ids):
        main_id = (fc_ids or flux_ids)[0]
        others = [str(i) for i in flux_ids if i != main_id]
        source = ["--pressure-sweep", str(pressure_id)] + (["--with", ",".join(others)] if others else [])
        for kind in ("collapse", "fc-collapse"):
            draw(f"main-{kind}.svg", [str(main_id), kind] + source)
            draw(f"main-{kind}-per-H.svg", [str(main_id), kind] + source + ["--phi-c-per-H"])
    write_json(os.path.join(args.out, "plots.json"), {"plots": commands})


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("step", choices=["submit", "wait", "fetch"])
    parser.add_argument("--server", required=True)
    parser.add_argument("--sweeps", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--jamflow", default="build/client/jamflow")
    parser.add_argument("--interval", type=float, default=30.0, help="seconds between progress lines")
    args = parser.parse_args()
    args.server = args.server.rstrip("/")
    try:
        {"submit": submit, "wait": wait, "fetch": fetch}[args.step](args)
    except ServerError as error:
        print(f"reproduce: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
