#!/usr/bin/env python3
"""Writes the reproduction page (docs/reproduction.md, or var/reproduction-quick.md) from the API
answers that pipeline.py fetched into the output folder. Every number on the page is read from
those JSON files (they are committed beside the page); nothing here fits or tunes anything, except
the finite-size extrapolation of phi_c(H), which is labelled as this script's own least squares.

Usage: report.py --out DIR --page FILE --set NAME --command TEXT
"""

import argparse
import json
import math
import os
import time

import estimate as cost_model  # scripts/reproduction/estimate.py, beside this script

PAPER = {"phi_c": 0.843, "phi_c_per_H": {200: 0.8425, 300: 0.8430, 400: 0.8430}, "B": 0.4, "mu_s": 0.1,
         "rho_s": 4 / math.pi}


def load(out, name):
    path = os.path.join(out, name)
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def fmt(x, digits=3):
    if x is None:
        return "–"
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e-3 and abs(x) < 1e4:
        return f"{x:.{digits}g}"
    return f"{x:.{digits - 1}e}"


def pm(x, err, digits=3):
    if x is None:
        return "–"
    return fmt(x, digits) + ("" if err is None else f" ± {fmt(err, 2)}")


def table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def slug(entry):
    return os.path.splitext(entry["file"])[0]


def figure(out_rel, plots, name, caption):
    entry = next((p for p in plots if p["file"] == name), None)
    if entry is None or not entry["ok"]:
        why = entry["error"] if entry else "not drawn"
        return f"*({caption}: no plot — {why})*"
    return f"![{caption}]({out_rel}/{name})\n\n*{caption}.* Regenerate: `{entry['command']}`"


def linear_fit(xs, ys):
    """Ordinary least squares y = a + b x: (a, b, a_err, b_err), or None with fewer than 3 points."""
    n = len(xs)
    if n < 3:
        return None
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return None
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    a = my - b * mx
    s2 = sum((y - a - b * x) ** 2 for x, y in zip(xs, ys)) / (n - 2)
    return a, b, math.sqrt(s2 * (1 / n + mx * mx / sxx)), math.sqrt(s2 / sxx)


def verdict(value, err, paper, err_name="standard errors"):
    """'yes' when value lies within 2 errors (err_name says which) of paper, else how many it is away."""
    if value is None:
        return "not measured"
    if not err:
        return f"{fmt(value)} against {fmt(paper)} (no error estimate)"
    if err >= abs(value):
        return "undetermined: the error is as large as the value"
    sigmas = abs(value - paper) / err
    return f"yes (within 2 {err_name})" if sigmas <= 2 else f"no: {sigmas:.1f} {err_name} away"


def collapse_verdict(scatter):
    if scatter is None:
        return "not measured (too few curves overlap)"
    return "yes (scatter <= 0.1)" if scatter <= 0.1 else f"no: scatter {scatter:.2f} > 0.1"


def small_sizes(out, by_role, fc_by_key):
    """The section's bullets, with the numbers read from the fetched answers."""
    lines = []
    for entry in by_role.get("pressure", [])[:1]:
        pressure = load(out, f"{slug(entry)}.pressure.json")
        shifts = [(s["H"], s["fit"]["phi_c"]) for s in pressure["series"] if s["fit"].get("ok")]
        if shifts:
            lines.append("- **phi_c shift**: " + "; ".join(
                f"H = {h:g}: phi_c = {p:.4f}, {PAPER['phi_c'] - p:.3f} below the paper's {PAPER['phi_c']}" for h, p in shifts)
                + ". phi_c rises with H towards the paper's value (the 1/H extrapolation is in the pressure "
                  "section); the collapses are shown with the common phi_c and with each H's own.")
        seeds = sorted({p["seed"] for s in pressure["series"] for p in s["points"]})
        lines.append(f"- **Seeds of the pressure points**: {len(seeds)} ({', '.join(map(str, seeds))}) per (phi0, H).")
    profile = load(out, "profile.json") or {"profiles": []}
    by_H = {}
    for p in profile["profiles"]:
        by_H.setdefault(p["H"], []).append(p)
    if by_H:
        lines.append("- **Plug width and slip against H** (the flowing end of each converged f_c bracket of the first "
                     "search, f/f_c just above 1): " + "; ".join(
                         f"H = {h:g}: plug half-width/H {fmt(sum(p['plug_half_width_over_H'] for p in ps) / len(ps), 2)}, "
                         f"slip u(plates)/U_M {fmt(sum(p['slip_fraction'] for p in ps) / len(ps), 2)} ({len(ps)} runs)"
                         for h, ps in sorted(by_H.items()))
                     + ". The paper's Eq:u has no slip (u = 0 at the plates) and a plug between two parabolic layers.")
    else:
        lines.append("- **Plug width and slip against H**: no converged f_c bracket with a flowing run yet.")
    spreads = []
    for (phi0, H), found in sorted(fc_by_key.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        values = [s["f_c"] for _, s in found if s.get("f_c")]
        if len(values) > 1:
            spreads.append((phi0, H, len(values), (max(values) - min(values)) / (sum(values) / len(values))))
    if spreads:
        ordered = sorted(x[3] for x in spreads)
        lines.append("- **Scatter of f_c between seeds**: (max - min)/mean " + ", ".join(
            f"{fmt(x[3], 2)} at (phi0 {fmt(x[0])}, H {fmt(x[1])}, {x[2]} seeds)" for x in spreads)
            + f"; median {fmt(ordered[len(ordered) // 2], 2)}. Near f_c the steady state depends on the packing, "
              "so a single seed's f_c is uncertain by about this much.")
    else:
        lines.append("- **Scatter of f_c between seeds**: no (phi0, H) has converged f_c searches on two seeds yet.")
    counts = {}
    for (phi0, H), found in fc_by_key.items():
        counts.setdefault(H, set()).update(seed for seed, s in found if s.get("f_c"))
    if counts:
        lines.append("- **Seeds of each f_c**: " + "; ".join(f"H = {h:g}: {len(sd)} seed(s) converged" for h, sd in sorted(counts.items()))
                     + " (the f_c table gives the seeds of each point).")
    return "\n".join(lines)


def claims_table(out, by_role):
    """One row per claim of the paper: its value, jamflow's, and whether the rule says it holds."""
    rows = []
    pressure = None
    for entry in by_role.get("pressure", [])[:1]:
        pressure = load(out, f"{slug(entry)}.pressure.json")
    if pressure:
        comb = pressure["combined"]["fit"]
        largest = max((s for s in pressure["series"] if s["fit"].get("ok")), key=lambda s: s["H"], default=None)
        if largest:
            rows.append([f"phi_c = 0.843 (Appendix A)", f"{pm(largest['fit']['phi_c'], largest['fit'].get('phi_c_err'), 4)} at H = {largest['H']:g} (largest here)",
                         verdict(largest["fit"]["phi_c"], largest["fit"].get("phi_c_err"), PAPER["phi_c"])])
        fits = [(s["H"], s["fit"]["phi_c"]) for s in pressure["series"] if s["fit"].get("ok")]
        line = linear_fit([1 / h for h, _ in fits], [p for _, p in fits])
        if line:
            rows.append(["phi_c = 0.843, extrapolated here to H -> inf", f"{pm(line[0], line[2], 4)} (straight line in 1/H over {len(fits)} H)",
                         verdict(line[0], line[2], PAPER["phi_c"])])
        rows.append(["B = 0.4 (P = B (phi0 - phi_c))", pm(comb.get("B"), comb.get("B_err")) + " (all H)",
                     verdict(comb.get("B"), comb.get("B_err"), PAPER["B"])])
    main = load(out, "main.collapse.json")
    main_per_H = load(out, "main.collapse-per-H.json")
    for label, c in (("common phi_c", main), ("phi_c per H", main_per_H)):
        if c and "unavailable" not in c:
            q = c["fc_scaling"]["quality"].get("rms_log_scatter")
            rows.append([f"f_c H = F(phi0 - phi_c) collapses (Eq:scaling_fc), {label}",
                         f"rms log scatter {fmt(q)} over {c['fc_scaling']['quality'].get('comparisons')} comparisons",
                         collapse_verdict(q)])
    if main and "unavailable" not in main:
        mu = main["fc_scaling"]["mu_s"]
        rows.append(["mu_s ~ 0.1 from Eq:fc", f"{pm(mu.get('mean'), mu.get('std'))} (mean ± std over rows); from the slope {fmt(mu.get('from_slope'))}",
                     verdict(mu.get("mean"), mu.get("std"), PAPER["mu_s"], "standard deviations of the rows")
                     if mu.get("mean") is not None else "not measured"])
        fl = main["flux_scaling"]
        rows.append(["Q/(H^2 sqrt(phi0 - phi_c)) collapses against f H/(phi0 - phi_c) (Eq:scaling)",
                     f"rms log scatter {fmt(fl['quality'].get('rms_log_scatter'))}", collapse_verdict(fl["quality"].get("rms_log_scatter"))])
        on = fl["onset_fit"]
        beta_paper = PAPER["rho_s"] * 0.85 / (2 * PAPER["mu_s"] * PAPER["B"])
        rows.append([f"onset Q ~ (beta x - 1)^2 with beta = rho_s phi0/(2 mu_s B) = {beta_paper:.3g}",
                     pm(on.get("beta"), on.get("beta_err")) if on.get("ok") else f"no fit: {on.get('reason')}",
                     verdict(on.get("beta"), on.get("beta_err"), beta_paper) if on.get("ok") else "not measured"])
    profile = load(out, "profile.json") or {"profiles": []}
    if profile["profiles"]:
        largest_H = max(p["H"] for p in profile["profiles"])
        ps = [p for p in profile["profiles"] if p["H"] == largest_H]
        plug = sum(p["plug_half_width_over_H"] for p in ps) / len(ps)
        slip = sum(p["slip_fraction"] for p in ps) / len(ps)
        shape = [p["eq_u_rms_with_slip"] for p in ps if p.get("eq_u_rms_with_slip") is not None]
        shape_text = f"; Eq:u's parabolic layers (with the measured slip) within rms {fmt(sum(shape) / len(shape), 2)} U_M" if shape else ""
        rows.append(["just above f_c a plug flows between two sheared layers, no slip at the plates (Eq:u)",
                     f"H = {largest_H:g}: plug half-width/H {fmt(plug, 2)}, slip u(plates)/U_M {fmt(slip, 2)}{shape_text}",
                     ("plug: yes" if plug > 0.05 else "plug: no (u peaks without a flat centre)") + "; " +
                     ("no slip: yes" if slip < 0.05 else f"no slip: no (the plates slip at {fmt(slip, 2)} U_M)")])
    for entry in by_role.get("flux", [])[-1:]:
        c = load(out, f"{slug(entry)}.continuum.json")
        if c and "unavailable" not in c:
            fit = c.get("fit", {})
            rows.append([f"the continuum model (section IV) gives Q(f) ({entry['name']}, no slip)",
                         (f"mu_s {pm(fit.get('mu_s'), fit.get('mu_s_err'))}, rms (Q_model - Q)/Q {fmt(c.get('Q_rms_rel_diff'))}"
                          if fit.get("ok") else f"fit failed: {fit.get('reason', '')[:80]}"),
                         (("yes (within 20 %)" if (c.get("Q_rms_rel_diff") or 1) <= 0.2 else f"no: Q off by {fmt(c.get('Q_rms_rel_diff'), 2)} rms")
                          if fit.get("ok") else "not measured")])
    return table(["claim of the paper", "jamflow, reduced set", "reproduced?"], rows)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--page", required=True)
    parser.add_argument("--set", required=True)
    parser.add_argument("--command", required=True)
    args = parser.parse_args()
    out = args.out
    out_rel = os.path.relpath(out, os.path.dirname(os.path.abspath(args.page)))
    index = load(out, "sweeps.json")["sweeps"]
    plots = (load(out, "plots.json") or {"plots": []})["plots"]
    by_role = {}
    for entry in index:
        by_role.setdefault(entry["role"], []).append(entry)
    md = []
    w = md.append

    w(f"# Reproducing the paper with jamflow ({args.set} set)\n")
    w(f"Generated by `{args.command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} from the "
      f"server's answers in `{out_rel}/` (one JSON file per endpoint and sweep, committed beside the "
      "plots). Every number below is the API's, through jamflow's own server and workers; the paper "
      "(Otsuki, Hayashi, Yoshii) works at L = 200, H = 200-400, these runs at the sizes in the table.\n")

    # ---- what ran ----
    w("## What ran\n")
    rows = []
    total_steps = 0
    for entry in index:
        sweep = load(out, f"{slug(entry)}.sweep.json") or {}
        jobs = (load(out, f"{slug(entry)}.jobs.json") or {"jobs": []})["jobs"]
        counts = sweep.get("counts", {})
        steps = sweep.get("particle_steps_done") or 0
        total_steps += steps
        req = entry["request"]
        forces = ("fc_search rel_tol " + fmt(req["fc_search"].get("rel_tol", 0.05))) if "fc_search" in req else (
            "f = 0" if entry["role"] == "pressure" else
            (f"{len(req['f'])} forces" if "f" in req else f"{req['f_range']['count']} forces {fmt(req['f_range']['min'])}..{fmt(req['f_range']['max'])}"))
        rows.append([f"`sweeps/{args.set}/{entry['file']}`", entry["id"], ", ".join(fmt(p) for p in req["phi0"]),
                     ", ".join(fmt(h) for h in req["H"]), fmt(req.get("defaults", {}).get("L", 200)),
                     ", ".join(str(s) for s in req.get("seeds", [1])), forces,
                     f"{counts.get('done', 0)}/{counts.get('total', len(jobs))}", counts.get("failed", 0), f"{steps:.3g}"])
    w(table(["file", "sweep", "phi0", "H", "L", "seeds", "forces", "done", "failed", "particle-steps"], rows))
    w(f"\nIn all {total_steps:.3g} particle-steps. Failed jobs (unstable runs) are left out of every fit, "
      "as the API does.\n")

    # ---- pressure and phi_c ----
    w("## Pressure P(phi0) at f = 0 and phi_c (paper: Appendix A, Fig. Pi; phi_c = 0.843, B = 0.4)\n")
    for entry in by_role.get("pressure", []):
        pressure = load(out, f"{slug(entry)}.pressure.json")
        rows = []
        Hs, phis, errs = [], [], []
        for series in pressure["series"]:
            fit, thr = series["fit"], series["threshold"]
            seeds = sorted({p["seed"] for p in series["points"]})
            rows.append([fmt(series["H"]), pm(fit.get("phi_c"), fit.get("phi_c_err"), 4), pm(fit.get("B"), fit.get("B_err")),
                         fmt(fit.get("residual_rms")), fit.get("points_used"), fmt(thr.get("phi_c"), 4) + f" ({thr['state']})",
                         len(seeds)])
            if fit.get("ok"):
                Hs.append(series["H"])
                phis.append(fit["phi_c"])
                errs.append(fit["phi_c_err"])
        comb = pressure["combined"]["fit"]
        rows.append(["all", pm(comb.get("phi_c"), comb.get("phi_c_err"), 4), pm(comb.get("B"), comb.get("B_err")),
                     fmt(comb.get("residual_rms")), comb.get("points_used"), fmt(pressure["combined"]["threshold"].get("phi_c"), 4), ""])
        rows.append(["paper (H = 200, 300, 400)", "0.8425, 0.8430, 0.8430", "0.4", "", "", "0.843", ""])
        w(table(["H", "phi_c (fit P = B (phi0 - phi_c))", "B", "rms residual", "points", "phi_c (P > 1e-5 rule)", "seeds"], rows))
        w("")
        w(figure(out_rel, plots, f"{slug(entry)}-pressure.svg", "P against phi0 with the fit per H"))
        w("")
        finite = pressure.get("finite_size") or {}
        source = pressure.get("source", "dynamic f = 0 plate pressure (an answer from before source=)")
        if finite.get("ok"):
            low, high = finite["interval95"]["low"], finite["interval95"]["high"]
            w(f"**Finite-size shift** (P from the {source} pressure). phi_c per H: "
              f"{', '.join(f'{p:.4f} at H = {h:g}' for h, p in zip(Hs, phis))}. The API's weighted fit of "
              f"phi_c(H) = phi_c_inf - c/H over {len(finite['channels'])} H (`/pressure` finite_size) gives "
              f"phi_c_inf = {finite['phi_c_inf']:.4f} ± {finite['phi_c_inf_err']:.4f} (95 %: {low:.4f} to {high:.4f}), "
              f"c = {finite['c']:.3g} ± {finite['c_err']:.2g}, against the paper's 0.843.\n")
        elif len(Hs) >= 2:
            fit = linear_fit([1 / h for h in Hs], phis)
            if fit:
                a, b, a_err, b_err = fit
                w(f"**Finite-size shift.** phi_c grows with H: {', '.join(f'{p:.4f} at H = {h:g}' for h, p in zip(Hs, phis))}. "
                  f"A straight line in 1/H (this page's own least squares over {len(Hs)} values of H, unweighted) gives "
                  f"phi_c(H) = {a:.4f} ± {a_err:.4f} {'-' if b < 0 else '+'} {abs(b):.3g}/H, so phi_c(H -> inf) = {a:.4f} ± {a_err:.4f} "
                  f"against the paper's 0.843.\n")
            else:
                w(f"**Finite-size shift.** phi_c {', '.join(f'{p:.4f} at H = {h:g}' for h, p in zip(Hs, phis))}; "
                  "too few H for an extrapolation (needs 3).\n")

    # ---- f_c ----
    fc_entries = by_role.get("fc", [])
    w("## Critical force f_c against phi0 per H (paper: Fig. f_phi)\n")
    w("The paper's rule: f_c is the smallest force with Q > Q_th = 1e-4 H^2 (bracket: largest force below "
      "it with Q <= Q_th). One f_c search per seed; the spread between seeds is the scatter near f_c.\n")
    fc_by_key = {}
    for entry in fc_entries:
        fc = load(out, f"{slug(entry)}.fc.json")
        seed = entry["request"].get("seeds", [1])[0]
        for s in (fc.get("search") or {}).get("series", []):
            fc_by_key.setdefault((s["phi0"], s["H"]), []).append((seed, s))
    rows = []
    for (phi0, H), found in sorted(fc_by_key.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        values = [s["f_c"] for _, s in found if s.get("f_c")]
        mean = sum(values) / len(values) if values else None
        spread = (max(values) - min(values)) / mean if len(values) > 1 else None
        per_seed = "; ".join(f"seed {seed}: {fmt(s.get('f_low'))}..{fmt(s.get('f_high'))} ({s['state']}, {s.get('jobs')} jobs)"
                             for seed, s in found)
        rows.append([fmt(phi0), fmt(H), fmt(mean), fmt(spread, 2) if spread is not None else "–", len(values), per_seed])
    w(table(["phi0", "H", "f_c (mean over seeds)", "(max - min)/mean", "seeds", "brackets"], rows))
    w("")
    for entry in fc_entries[:1]:
        w(figure(out_rel, plots, f"{slug(entry)}-fc.svg", "f_c against phi0 per H"))
        w("")

    # ---- f_c collapse ----
    w("## Collapse f_c H = F(phi0 - phi_c) (paper: Eq:scaling_fc, Fig. phi-phi_cH_VS_f_c) and mu_s from Eq:fc\n")
    w("Quality: the API's `rms_log_scatter` (0 is a perfect collapse, 0.1 about 10% scatter between the "
      "curves of different H). mu_s per row is f_c rho_s phi0 H/(2 Pi(phi0)) with Pi the family's relaxed "
      "plate pressure (Eq:fc); the paper's data give about 0.1. The first rows are the page's main "
      "collapse (the first f_c search with every Q(f) grid joined); then one row per f_c search (seed).\n")

    def fc_row(label, c):
        fcs = c["fc_scaling"]
        if c.get("phi_c_per_H"):
            phi_c_text = "per H: " + ", ".join(f"{p['phi_c']:.4f} (H {p['H']:g})" for p in c["phi_c_per_H"])
        else:
            phi_c_text = f"common {fmt(c['phi_c'], 4)}"
        return [label, phi_c_text, len(fcs["rows"]), fmt(fcs["quality"].get("rms_log_scatter")),
                fcs["quality"].get("comparisons"), pm(fcs.get("F_slope"), fcs.get("F_slope_err")),
                pm(fcs["mu_s"].get("mean"), fcs["mu_s"].get("std")), fmt(fcs["mu_s"].get("from_slope"))]

    rows = []
    for suffix in ("collapse", "collapse-per-H"):
        c = load(out, f"main.{suffix}.json")
        if c and "unavailable" not in c:
            rows.append(fc_row("main", c))
        elif c:
            rows.append(["main", c["unavailable"], "", "", "", "", "", ""])
    for entry in fc_entries:
        seed = entry["request"].get("seeds", [1])[0]
        for suffix in ("collapse", "collapse-per-H"):
            c = load(out, f"{slug(entry)}.{suffix}.json")
            if c and "unavailable" not in c:
                rows.append(fc_row(f"{entry['name']} (seed {seed})", c))
    w(table(["collapse", "phi_c", "rows", "rms log scatter", "comparisons", "F slope (f_c H per unit phi0 - phi_c)",
             "mu_s (mean ± std)", "mu_s from slope"], rows))
    w("")
    w(figure(out_rel, plots, "main-fc-collapse.svg", "f_c H against phi0 - phi_c, one common phi_c"))
    w("")
    w(figure(out_rel, plots, "main-fc-collapse-per-H.svg", "f_c H against phi0 - phi_c(H), each H its own phi_c"))
    w("")

    # ---- flux collapse ----
    w("## Collapse of Q (paper: Eq:scaling, Fig. f_c_Q_scalinng)\n")
    w("Q/(H^2 sqrt(phi0 - phi_c)) against f H/(phi0 - phi_c); the onset fit y = alpha (beta x - 1)^2 over "
      "flowing points with 0 < (f - f_c)/f_c <= 1. The paper's beta = rho_s phi0/(2 mu_s B) "
      f"is {PAPER['rho_s'] * 0.85 / (2 * PAPER['mu_s'] * PAPER['B']):.3g} for phi0 = 0.85, mu_s = 0.1, B = 0.4.\n")
    rows = []
    for suffix in ("collapse", "collapse-per-H"):
        c = load(out, f"main.{suffix}.json")
        if not c or "unavailable" in c:
            continue
        fl = c["flux_scaling"]
        on = fl["onset_fit"]
        label = "per H" if c.get("phi_c_per_H") else f"common {fmt(c['phi_c'], 4)}"
        rows.append([label, len(fl["rows"]), fmt(fl["quality"].get("rms_log_scatter")), fl["quality"].get("comparisons"),
                     pm(on.get("alpha"), on.get("alpha_err")), pm(on.get("beta"), on.get("beta_err")),
                     on.get("points_used"), "" if on.get("ok") else on.get("reason")])
    w(table(["phi_c", "rows", "rms log scatter", "comparisons", "alpha", "beta", "onset points", "fit note"], rows))
    w("")
    w(figure(out_rel, plots, "main-collapse.svg", "Q collapse, one common phi_c"))
    w("")
    w(figure(out_rel, plots, "main-collapse-per-H.svg", "Q collapse, each H its own phi_c"))
    w("")
    for entry in by_role.get("flux", []):
        w(figure(out_rel, plots, f"{slug(entry)}-flux.svg", f"Q(f) of {entry['name']} with the Q_th line"))
        w("")

    # ---- velocity profile ----
    w("## Velocity profile just above f_c at the largest H (paper: Fig. Velocity, Eq:u)\n")
    for entry in by_role.get("flux", [])[-1:]:
        w(figure(out_rel, plots, f"{slug(entry)}-profile.svg", "u(z) of the flowing runs at the largest H"))
        w("")
    profile = load(out, "profile.json")
    if profile:
        w("Against Eq:u (u = U_M (1 - zeta^2) in the sheared layers, zeta = (|z| - H/2 + l)/l, a plug of "
          "half-width H/2 - l, u = 0 at the plates), with l taken from the measured plug: the rms of "
          "(u - u_Eq:u)/U_M over the layers, once with the paper's no-slip boundary and once with the layers "
          "starting from the measured slip velocity.\n")
        w(table(["phi0", "H", "f", "f/f_c", "U_M (centre)", "u at the plates / U_M (slip)", "plug half-width / H",
                 "Eq:u rms (no slip)", "Eq:u rms (measured slip)", "source job"],
                [[fmt(p["phi0"]), fmt(p["H"]), fmt(p["f"]), fmt(p.get("f_over_fc")), fmt(p["U_M"]),
                  fmt(p["slip_fraction"]), fmt(p["plug_half_width_over_H"]), fmt(p.get("eq_u_rms"), 2),
                  fmt(p.get("eq_u_rms_with_slip"), 2), p["job_id"]] for p in profile["profiles"]]))
        w("")

    # ---- continuum ----
    w("## The continuum model of section IV against the measurement\n")
    w("Fitted by `GET /v1/sweeps/{id}/continuum` (docs/continuum.md): mu_s, mu_2 and I_0 of Eq:mcI from the "
      "measured local rheology (mu against I) and Q(f), with the pressure Pi(phi0) measured per (phi0, H). "
      "Two boundary conditions: the model's no-slip Eq:BC, and the plates' measured slip velocity added to "
      "the model's flux (`?slip=measured`). The paper's values are not fitted numbers but the model's "
      "assumptions (mu_s ~ 0.1 in its estimate of f_c).\n")
    rows, channel_rows = [], []
    for entry in by_role.get("flux", []) + fc_entries:
        for suffix, boundary in (("continuum", "no slip"), ("continuum-slip", "measured slip")):
            c = load(out, f"{slug(entry)}.{suffix}.json")
            if not c:
                continue
            if "unavailable" in c:
                rows.append([entry["name"], boundary, "unavailable: " + c["unavailable"][:80]] + ["–"] * 6)
                continue
            fit = c.get("fit", {})

            rows.append([entry["name"], boundary, "ok" if fit.get("ok") else f"failed: {fit.get('reason', '')[:110]}",
                         pm(fit.get("mu_s"), fit.get("mu_s_err")), pm(fit.get("mu_2"), fit.get("mu_2_err")),
                         pm(fit.get("I_0"), fit.get("I_0_err")), fmt(fit.get("chi2_reduced")),
                         fmt(c.get("Q_rms_rel_diff")), fmt(c.get("Q_compared"))])
            for series in c.get("series", []):
                measured = series.get("f_c_measured", {})
                channel_rows.append([entry["name"], boundary, fmt(series.get("phi0")), fmt(series.get("H")),
                                     fmt(measured.get("f_c")), fmt(series.get("f_c_predicted")),
                                     str(sum(1 for p in series.get("points", []) if p.get("status") == "flowing"))])
    if rows:
        w(table(["sweep", "boundary", "fit", "mu_s", "mu_2", "I_0", "chi2/dof", "rms (Q_model - Q)/Q", "Q points"], rows))
        w("")
        w(table(["sweep", "boundary", "phi0", "H", "f_c measured", "f_c predicted", "flowing runs"], channel_rows))
        w("")
        for entry in by_role.get("flux", [])[-1:]:
            w(figure(out_rel, plots, f"{slug(entry)}-continuum.svg", "measured Q(f) and the fitted model (no slip)"))
            w("")
    else:
        w("No sweep has a continuum fit yet.\n")

    # ---- small sizes ----
    w("## What the small sizes change\n")
    w(small_sizes(out, by_role, fc_by_key))
    w("")
    w("## The paper's own sizes: what they would cost\n")
    w("`sweeps/paper/` holds the paper's sweeps (L = 200, H = 200, 300, 400). Their cost, estimated by "
      "`scripts/reproduction/estimate.py --costs " + os.path.join(out, "costs.json") + " sweeps/paper --markdown` "
      "from the jobs of this run (its model is in the script's docstring):\n")
    try:
        w("\n".join(cost_model.estimate(os.path.join(out, "costs.json"), os.path.join(
            os.path.dirname(os.path.abspath(__file__)), "..", "..", "sweeps", "paper"), markdown=True)))
    except (OSError, ValueError, KeyError, cost_model.EstimateError) as error:
        w(f"*(no estimate: {error})*")
    w("")
    w("## The paper's claims, one by one\n")
    w("The rule of the last column, fixed before the data: a number with a standard error agrees when it "
      "lies within 2 standard errors of the paper's value; a collapse holds when its rms log scatter is at "
      "most 0.1 (curves of different H within about 10 % of each other). Nothing was tuned to pass it.\n")
    w(claims_table(out, by_role))
    w("")

    os.makedirs(os.path.dirname(os.path.abspath(args.page)), exist_ok=True)
    with open(args.page, "w", encoding="utf-8") as f:
        f.write("\n".join(md).rstrip() + "\n")
    print(f"  wrote {args.page}")


if __name__ == "__main__":
    main()
