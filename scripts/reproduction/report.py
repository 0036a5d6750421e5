#!/usr/bin/env python3
"""Writes the reproduction page (docs/reproduction.md, or var/reproduction-quick.md): ONE table of
the paper's claims with jamflow's number, its interval and a verdict, from the answers pipeline.py
fetched into the record folder. The verdict rules (RULES below) are fixed in this file before the
run's data exist; the page prints them. phi_c and B are the API's (`/pressure`'s fit, the rule
of server/analysis pressure_fit, quoted in its rule_fit); what this script computes itself (mu_s,
the f_c H ratios, the cost extrapolation) is named as its own on the page.

Usage: report.py --out RECORD_DIR --plots PLOT_DIR --page FILE --set NAME --command TEXT
"""

import argparse
import json
import math
import os
import statistics
import time

RHO_S = 4 / math.pi
PAPER = {"phi_c": 0.843, "phi_c_H": {200: 0.8425, 300: 0.8430, 400: 0.8430}, "B": 0.4}
# The slope of a straight line through Pi over phi0 - phi_c up to 0.065 (docs/records/pressure-B-2026-12-25):
# an interval of B that also holds it does not tell the paper's 0.4 from the line's answer.
B_STRAIGHT_LINE = 0.5
SLIP_RANGE = 2.0  # slip is judged over the flowing runs with f/f_c <= 2 (issue 31, 3(b))
# f_c measured elsewhere with the same estimator and the same scene (L = 50), used for a (phi0, H) whose
# own search in this run has no interval yet; the page marks such rows.
REFERENCE_FC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "records",
                            "f50-real-2026-12-25", "results.jsonl")

RULES = [
    ("phi_c", "reproduced when the paper's 0.843 lies inside the 95 % interval of phi_c_inf, the "
              "API's weighted fit of phi_c(H) = phi_c_inf - c/H over the per-H fits of the static Pi."),
    ("phi_c at H = 200", "the paper's 0.8425 against this run's H = 200 static sweep (L = 100): reproduced "
                         "when 0.8425 lies inside the 95 % interval of the API's phi_c(200); the 1/H law of "
                         "the row above predicts phi_c_inf - c/200, shown beside it."),
    ("B", "Lim:Pi is a limit: B is the slope of Pi at phi_c, the API's fit Pi = B x + C x^2 "
          "(x = phi0 - phi_c, phi_c free) over the phi0 levels where every seed is jammed, with its 95 % "
          "interval (`/pressure`, rule_fit). Reproduced when 0.4 lies inside the interval at every H, "
          "undecided where an interval also holds 0.5 (a straight line's B over a wide phi0 range, "
          "docs/records/pressure-B-2026-12-25: the data then do not tell 0.4 from it). "
          "(This rule was chosen after the L = 100 record of 2026-12-25 had been fitted and rewritten for the "
          "API's fit before this run's pressure answers were read; the run here is new data.)"),
    ("Eq:fc, one mu_s", "mu_s = f_c rho_s phi0 H / (2 Pi) per (phi0, H), its interval from f_c's 95 % "
                        "interval (Pi's seed error is below 2 %). Reproduced when all intervals share a value."),
    ("f_c H collapse", "R = f_c H / (phi0 - phi_c) per (phi0, H); interval from f_c's and phi_c's 95 % "
                       "intervals together. Reproduced when all intervals share a value; judged once with "
                       "phi_c(H) of each H, once with phi_c_inf."),
    ("Q collapse", "the API's rms_log_scatter of Q/(H^2 sqrt(phi0 - phi_c)) against f H/(phi0 - phi_c) "
                   "over every flowing point; reproduced when <= 0.1 (curves within about 10 %)."),
    ("Eq:u", "no slip (f/f_c from finished f_c series only): u_w/U_M, the velocity at the plates' line extrapolated from the first two bins "
             "(1.5 u_1 - 0.5 u_2) over the plug's; reproduced when its median over the flowing grid runs with "
             "f/f_c <= 2 is below 0.1 (Eq:u's parabola gives about 0 at any layer width, a sliding plug 1)."),
    ("f_c series", "only finished series (converged, or stopped at max_jobs with the interval they have) "
                   "enter the verdicts; a series still running is listed below and left out."),
    ("Q_th", "reproduced when, for every f_c series, the f_50 at Q_th lies inside the 95 % interval of the "
             "f_50 refitted with each run's side of Q_th/4 (the same estimator, bench/f50_estimate)."),
]


def load(folder, name):
    path = os.path.join(folder, name)
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def fmt(x, digits=3):
    if x is None:
        return "–"
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    if x == 0:
        return "0"
    if 1e-3 <= abs(x) < 1e4:
        return f"{x:.{digits}g}"
    return f"{x:.{digits - 1}e}"


def interval(low, high, digits=3):
    return f"{fmt(low, digits)}–{fmt(high, digits)}"


def table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def slug(entry):
    return os.path.splitext(entry["file"])[0]


def common_value(intervals):
    """Whether closed intervals [(low, high)] share a point, and the span of lows and highs."""
    lows = [lo for lo, _ in intervals]
    highs = [hi for _, hi in intervals]
    return max(lows) <= min(highs), max(lows), min(highs)


class Run:
    """The fetched answers of one reproduction run, and the quantities the claims need."""

    def __init__(self, out):
        self.out = out
        self.index = load(out, "sweeps.json")["sweeps"]
        self.by_role = {}
        for entry in self.index:
            self.by_role.setdefault(entry["role"], []).append(entry)
        self.pressure = None
        for entry in self.by_role.get("pressure", [])[:1]:
            self.pressure = load(out, f"{slug(entry)}.pressure.json")
        self.finite = (self.pressure or {}).get("finite_size") or {}
        self.phi_c_large_H = {}  # the per-H fits of the set's other pressure sweeps (H beyond the main one's)
        self.large_H_threshold, self.large_H_relaxed = {}, {}
        self.pressure_large_H = []  # those sweeps' series, for the pressure table
        for entry in self.by_role.get("pressure", [])[1:]:
            other = load(out, f"{slug(entry)}.pressure.json") or {}
            self.pressure_large_H += other.get("series", [])
            for s in other.get("series", []):
                self.large_H_threshold[s["H"]] = s["threshold"]
                if s["fit"].get("ok"):
                    self.phi_c_large_H[s["H"]] = s["fit"]
            for j in (load(out, f"{slug(entry)}.relaxed.json") or {"jobs": []})["jobs"]:
                self.large_H_relaxed.setdefault(j["H"], []).append(j)
        self.phi_c_H = {s["H"]: s["fit"] for s in (self.pressure or {}).get("series", []) if s["fit"].get("ok")}
        self.series = []  # every f50 series: (entry, series, search)
        for entry in self.by_role.get("fc", []):
            fc = load(out, f"{slug(entry)}.fc.json") or {}
            search = fc.get("search") or {}
            for s in search.get("series", []):
                self.series.append((entry, s, search))

    def sizes(self):
        """'L = 50, H = 25, 50, 100 (L = 100 at H = 200)': the set's sizes from its requests."""
        by_L = {}
        for entry in self.index:
            L = (entry["request"].get("defaults") or {}).get("L", 200)
            by_L.setdefault(L, set()).update(entry["request"]["H"])
        parts = [f"L = {fmt(L)}, H = {', '.join(fmt(h) for h in sorted(Hs))}" for L, Hs in
                 sorted(by_L.items(), key=lambda item: -len(item[1]))]
        return parts[0] + (f" ({'; '.join(parts[1:])})" if len(parts) > 1 else "")

    def Pi(self, phi0, H):
        """Mean static Pi over seeds at (phi0 requested, H), its standard error, and the realised phi0."""
        for s in (self.pressure or {}).get("series", []):
            if s["H"] != H:
                continue
            pts = [p for p in s["points"] if abs(p["phi0_requested"] - phi0) < 1e-9 and p["P"] is not None]
            if not pts:
                return None
            Ps = [p["P"] for p in pts]
            se = statistics.stdev(Ps) / math.sqrt(len(Ps)) if len(Ps) > 1 else None
            return statistics.fmean(Ps), se, statistics.fmean(p["phi0"] for p in pts)
        return None

    def slopes(self):
        """The API's B per H (the slope of Pi at phi_c) with its 95 % interval: {H: fit}."""
        return {H: fit for H, fit in self.phi_c_H.items() if fit.get("B_interval95")}

    def derived(self, row):
        """mu_s (Eq:fc) and R = f_c H/(phi0 - phi_c) with phi_c(H) and with phi_c_inf, added to an f_c row."""
        pi = self.Pi(row["phi0"], row["H"])
        if not (row.get("f_c") and row.get("low") and pi):
            return row
        P, _, phi_real = pi
        H = row["H"]
        k = RHO_S * phi_real * H / (2 * P)
        row.update(mu_s=row["f_c"] * k, mu_low=row["low"] * k, mu_high=row["high"] * k, Pi=P, phi_real=phi_real)
        fit = self.phi_c_H.get(H) or {}
        band = fit.get("phi_c_interval95") or {}
        inf = self.finite.get("interval95") or {}
        for key, phi_c, low, high in (("R_H", fit.get("phi_c"), band.get("low"), band.get("high")),
                                      ("R_inf", self.finite.get("phi_c_inf"), inf.get("low"), inf.get("high"))):
            if phi_c is None or low is None or high is None or phi_real - high <= 0:
                continue
            row[key] = (row["f_c"] * H / (phi_real - phi_c), row["low"] * H / (phi_real - low),
                        row["high"] * H / (phi_real - high))
        return row

    def fc_rows(self):
        """Per f50 series: f_c with its interval, mu_s (Eq:fc), R with phi_c(H) and with phi_c_inf."""
        rows = []
        for entry, s, search in self.series:
            row = {"name": entry["name"], "phi0": s["phi0"], "H": s["H"], "state": s["state"], "reason": s.get("reason"),
                   "f_c": s.get("f_c"), "low": s.get("ci_low"), "high": s.get("ci_high"), "runs": s.get("runs"),
                   "seeds": s.get("seeds"), "w": s.get("w"), "particle_steps": search.get("particle_steps_used")}
            rows.append(self.derived(row))
        have = {(r["phi0"], r["H"]) for r in rows if r.get("f_c") and r["state"] in ("converged", "stopped")}
        for ref in reference_fc():
            if (ref["phi0"], ref["H"]) not in have:
                rows = [r for r in rows if (r["phi0"], r["H"]) != (ref["phi0"], ref["H"])]
                rows.append(self.derived(ref))
        return rows

    def slip_rows(self, fc_rows):
        fc_of = {(r["phi0"], r["H"]): r for r in fc_rows if r.get("f_c")}
        rows = []
        for p in (load(self.out, "profiles.json") or {"profiles": []})["profiles"]:
            r = fc_of.get((p["phi0"], p["H"]))
            ratio = p["f"] / r["f_c"] if r else None
            rows.append(dict(p, f_over_fc=ratio, fc_final=bool(r) and r["state"] in FINISHED))
        return sorted(rows, key=lambda p: (p["H"], p["phi0"], p["f"]))


def phi_c_band(fit):
    """phi_c with the API's 95 % interval, marked where Fieller's set has no bound within 0.5."""
    band = fit["phi_c_interval95"]
    text = f"{fit['phi_c']:.4f} ({band['low']:.4f}–{band['high']:.4f})"
    return text if band.get("bounded", True) else text + ", not bounded: the levels do not pin phi_c"


def reference_fc():
    """The f_c rows of REFERENCE_FC (bench/f50-real's reference design), in fc_rows' shape."""
    if not os.path.exists(REFERENCE_FC):
        return []
    out = []
    with open(REFERENCE_FC, encoding="utf-8") as f:
        for line in f:
            r = json.loads(line)
            if r.get("step") != "reference":
                continue
            e = r["estimate"]
            out.append({"name": "record f50-real-2026-12-25 (8 forces x 8 seeds)", "phi0": r["phi0"], "H": r["H"],
                        "state": "reference", "reason": "", "f_c": e["f_c"], "low": e["ci_low"], "high": e["ci_high"],
                        "runs": e["runs"], "seeds": e["seeds"], "w": e["w"], "particle_steps": r["particle_steps"]})
    return out


FINISHED = ("converged", "stopped", "reference")  # series whose interval the verdicts use


def claims(run, fc_rows, slopes, slips, thresholds, collapses):
    rows = []
    fc_rows = [r for r in fc_rows if r["state"] in FINISHED]
    f = run.finite
    if f.get("ok"):
        lo, hi = f["interval95"]["low"], f["interval95"]["high"]
        rows.append(["phi_c = 0.843 (Appendix A)", "0.843",
                     f"phi_c_inf = {f['phi_c_inf']:.4f} (95 %: {lo:.4f}–{hi:.4f}), c = {f['c']:.2f} ± {f['c_err']:.2f}; "
                     + ", ".join(f"phi_c({h:g}) = {c['phi_c']:.4f}" for h, c in sorted(run.phi_c_H.items())),
                     "reproduced" if lo <= PAPER["phi_c"] <= hi else "not reproduced", "no"])
        pred = f["phi_c_inf"] - f["c"] / 200
        err = math.hypot(f["phi_c_inf_err"], f["c_err"] / 200)
        big = run.phi_c_large_H.get(200.0)
        if big:
            lo2, hi2 = big["phi_c_interval95"]["low"], big["phi_c_interval95"]["high"]
            rows.append(["phi_c(H) = 0.8425 at H = 200 (0.8430 at 300, 400)", "0.8425",
                         f"phi_c(200) = {big['phi_c']:.4f} (95 %: {lo2:.4f}–{hi2:.4f}), L = 100; the 1/H law predicted "
                         f"{pred:.4f} ± {err:.4f}", "reproduced" if lo2 <= 0.8425 <= hi2 else "not reproduced",
                         "H = 200 measured; 300, 400 not run"])
        elif run.large_H_threshold.get(200.0):
            t, relaxed = run.large_H_threshold[200.0], run.large_H_relaxed.get(200.0, [])
            unconverged = [j for j in relaxed if not j["converged"]]
            text = (f"P > 1e-5 rule: {t.get('state')}, phi0 below {fmt(t.get('phi0_below'), 4)}, above {fmt(t.get('phi0_above'), 4)}"
                    f" (L = 100, {len(relaxed)} jobs); the 1/H law predicted {pred:.4f} ± {err:.4f}")
            if unconverged:
                text += (f"; FIRE did not reach max |F| < 1e-9 on {len(unconverged)} jobs (phi0 "
                         + ", ".join(sorted({f"{j['phi0']:.4f}" for j in unconverged})) + ", max |F| "
                         + f"{min(j['max_force'] for j in unconverged):.1e}–{max(j['max_force'] for j in unconverged):.1e})")
            decided = t.get("state") == "bracketed" and not any(j["phi0"] >= (t.get("phi0_above") or 9) - 1e-9 for j in unconverged)
            verdict = "needs H >= 200 (no fit at H = 200)"
            if decided:
                verdict = "reproduced" if t["phi0_below"] < 0.8425 <= t["phi0_above"] else "not reproduced"
            rows.append(["phi_c(H) = 0.8425 at H = 200 (0.8430 at 300, 400)", "0.8425", text, verdict, "yes"])
        else:
            rows.append(["phi_c(H) = 0.8425 at H = 200 (0.8430 at 300, 400)", "0.8425",
                         f"not run; the 1/H law predicts phi_c(200) = {pred:.4f} ± {err:.4f}", "needs H >= 200", "yes"])
    else:
        rows.append(["phi_c = 0.843 (Appendix A)", "0.843", "no finite-size fit: " + str(f.get("reason")), "not measured", "no"])
    good = {h: s for h, s in slopes.items() if s}
    if good:
        band = {h: (s["B_interval95"]["low"], s["B_interval95"]["high"]) for h, s in good.items()}
        ok = all(lo <= PAPER["B"] <= hi for lo, hi in band.values())
        undecided = any(lo <= B_STRAIGHT_LINE <= hi for lo, hi in band.values())
        rows.append(["Pi = B (phi0 - phi_c), B = 0.4 (Lim:Pi, Fig. Pi)", "0.4",
                     "slope at phi_c " + "; ".join(f"H {h:g}: {s['B']:.2f} ({band[h][0]:.2f}–{band[h][1]:.2f}, "
                                                   f"{s['model']}, C = {s['C']:.2g})" for h, s in sorted(good.items())),
                     ("undecided" if undecided else "reproduced") if ok else "not reproduced", "no"])
    with_mu = [r for r in fc_rows if r.get("mu_s")]
    if with_mu:
        shared, lo, hi = common_value([(r["mu_low"], r["mu_high"]) for r in with_mu])
        rows.append(["Eq:fc: f_c = 2 mu_s Pi / (rho_s phi0 H) with one mu_s", "(no number given)",
                     "mu_s " + "; ".join(f"({r['phi0']:g}, {r['H']:g}): {r['mu_s']:.3f} ({r['mu_low']:.3f}–{r['mu_high']:.3f})" for r in with_mu),
                     ("reproduced" if shared else "not reproduced") + f" ({len(with_mu)} series)", "no"])
    for key, label in (("R_H", "phi_c(H)"), ("R_inf", "phi_c_inf")):
        have = [r for r in fc_rows if r.get(key)]
        if len(have) >= 2:
            shared, lo, hi = common_value([(r[key][1], r[key][2]) for r in have])
            rows.append([f"f_c H = F(phi0 - phi_c) collapses (Eq:scaling_fc), with {label}", "collapse",
                         "f_c H/(phi0 - phi_c) " + "; ".join(f"({r['phi0']:g}, {r['H']:g}): {r[key][0]:.3g} ({r[key][1]:.3g}–{r[key][2]:.3g})" for r in have),
                         "reproduced" if shared else "not reproduced", "no"])
    for suffix, label in (("collapse-per-H", "phi_c(H)"), ("collapse-phi-c-inf", "phi_c_inf")):
        c = collapses.get(suffix)
        if c and "unavailable" not in c:
            q = c["flux_scaling"]["quality"]
            s = q.get("rms_log_scatter")
            rows.append([f"Q/(H^2 sqrt(phi0 - phi_c)) collapses against f H/(phi0 - phi_c) (Eq:scaling), with {label}", "collapse",
                         f"rms log scatter {fmt(s)} over {q.get('comparisons')} comparisons, {len(c['flux_scaling']['rows'])} points",
                         "not measured" if s is None else ("reproduced" if s <= 0.1 else "not reproduced"), "no"])
    near = [p for p in slips if p.get("f_over_fc") and p["fc_final"] and p["f_over_fc"] <= SLIP_RANGE]
    if near:
        med = statistics.median(p["slip"] for p in near)
        rows.append(["Eq:u: plug between two sheared layers, u = 0 at the plates (Fig. Velocity)", "u_w/U_M = 0",
                     f"median u_w/U_M = {med:.2f} over {len(near)} runs at f/f_c <= {SLIP_RANGE:g} (range "
                     f"{min(p['slip'] for p in near):.2f}–{max(p['slip'] for p in near):.2f})",
                     "reproduced" if med < 0.1 else "not reproduced", "yes (the paper's own H = 400)"])
    elif slips:
        rows.append(["Eq:u: u = 0 at the plates", "u_w/U_M = 0", "no flowing grid run with a measured f_c and f/f_c <= 2",
                     "not measured", "yes"])
    series = [t for t in (thresholds or {}).get("series", []) if t["api"].get("state") in FINISHED
              and t.get("Q_th") and t.get("Q_th/4")
              and t["Q_th"].get("ok") and t["Q_th/4"].get("ok")]
    if series:
        held = [t for t in series if t["Q_th/4"]["ci_low"] <= t["Q_th"]["f_c"] <= t["Q_th/4"]["ci_high"]]
        rows.append(["f_c unchanged for a smaller Q_th", "unchanged",
                     "; ".join(f"({t['phi0']:g}, {t['H']:g}): {fmt(t['Q_th']['f_c'])} at Q_th, {fmt(t['Q_th/4']['f_c'])} "
                               f"({interval(t['Q_th/4']['ci_low'], t['Q_th/4']['ci_high'])}) at Q_th/4" for t in series),
                     ("reproduced" if len(held) == len(series) else "not reproduced") + f" (held in {len(held)} of {len(series)})", "no"])
    return rows


def cost_rows(run, fc_rows, costs):
    """Measured particle-steps per f50 series against H, the power law through them, and the paper's sizes."""
    per_H = {}
    for r in fc_rows:
        if r.get("particle_steps") and r["state"] in ("converged", "stopped"):
            per_H.setdefault(r["H"], []).append(r["particle_steps"] / max(1, sum(1 for q in fc_rows if q["name"] == r["name"])))
    rates = [j["particle_steps_per_s"] for j in (costs or {}).get("jobs", []) if j.get("particle_steps_per_s")]
    rate = statistics.median(rates) if rates else None
    points = sorted((h, statistics.fmean(v)) for h, v in per_H.items())
    fit = None
    if len(points) >= 2:
        xs = [math.log(h) for h, _ in points]
        ys = [math.log(c) for _, c in points]
        mx, my = statistics.fmean(xs), statistics.fmean(ys)
        b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        fit = (math.exp(my - b * mx), b)
    return points, fit, rate


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--plots", required=True)
    parser.add_argument("--page", required=True)
    parser.add_argument("--set", required=True)
    parser.add_argument("--command", required=True)
    args = parser.parse_args()
    page_dir = os.path.dirname(os.path.abspath(args.page))
    out_rel = os.path.relpath(args.out, page_dir)
    plots_rel = os.path.relpath(args.plots, page_dir)
    run = Run(args.out)
    fc_rows = run.fc_rows()
    slopes = run.slopes()
    slips = run.slip_rows(fc_rows)
    thresholds = load(args.out, "thresholds.json")
    collapses = {k: load(args.out, f"main.{k}.json") for k in ("collapse-per-H", "collapse-phi-c-inf")}
    costs = load(args.out, "costs.json")
    md = []
    w = md.append

    w(f"# Reproducing the paper with jamflow ({args.set} set)\n")
    w(f"Generated by `{args.command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} from the server's "
      f"answers in `{out_rel}/` (one JSON file per endpoint and sweep). Every number is the API's, through "
      "jamflow's own server and workers, or computed from those answers by `scripts/reproduction/report.py` "
      "where a row says so. The paper (Otsuki, Hayashi, Yoshii) works at L = 200, H = 200-400; this run at "
      f"{run.sizes()}. f_c is f_50 with its 95 % interval over fresh seeds (docs/analysis.md, "
      "\"f_c as a measurement\"); Pi is the static FIRE-relaxed pressure (`/pressure` source=static).\n")

    w("## The paper's claims\n")
    w("Verdicts follow the rules below, written into `scripts/reproduction/report.py` before this run's "
      "data existed. The last column says whether deciding the claim needs H >= 200.\n")
    w(table(["claim", "paper", "jamflow (95 % intervals)", "verdict", "needs H >= 200"],
            claims(run, fc_rows, slopes, slips, thresholds, collapses)))
    w("")
    w("Rules:\n")
    for name, rule in RULES:
        w(f"- **{name}**: {rule}")
    w("")

    w("Where the rows come from, and what else was checked:\n")
    w("- B: docs/records/pressure-B-2026-12-25 fits Pi under every variant the issue names: the phi0 range, "
      "phi0 counted over H - 1, the virial for the plate pressure, static against flowed packings, and H. "
      "Only the phi0 range moves B by more than 3 %.")
    w("- Slip: the u(z) of the grids' runs, table below. u_1 is the first layer of mobile disks. When "
      "u_1 and u_2 are both near U_M, the plug slides on the plate disks. A sheared layer thinner than "
      "the bins would instead show as u_1 well below u_2.")
    w("- Q_th: docs/records/fc-threshold-2026-12-25 made the same check with the 2026-12-19 one-seed "
      "brackets.\n")
    w("## Behind the rows\n")
    w("**Pressure** (static Pi, `/pressure`): per H the API's fit, " + str((run.pressure or {}).get("rule_fit", "")) + ".\n")
    rows = []
    for s in (run.pressure or {}).get("series", []) + (run.pressure_large_H or []):
        fit = s["fit"]
        ok = fit.get("ok")
        rows.append([fmt(s["H"]), fit.get("model") or "–",
                     phi_c_band(fit) if ok else "–",
                     f"{fit['B']:.3f} ({fit['B_interval95']['low']:.3f}–{fit['B_interval95']['high']:.3f})" if ok else "–",
                     f"{fit['C']:.2f} ± {fit['C_err']:.2f}" if ok else fit.get("reason", "–"),
                     f"{fit.get('levels_used')}/{fit.get('points_used')}",
                     s["threshold"].get("state") + (f" ({fmt(s['threshold'].get('phi0_below'), 4)}–{fmt(s['threshold'].get('phi0_above'), 4)})"
                                                    if s["threshold"].get("state") == "bracketed" else ""),
                     len({p["seed"] for p in s["points"]})])
    w(table(["H", "model", "phi_c (95 %)", "B = slope at phi_c (95 %)", "C", "levels/points", "P > 1e-5 rule", "seeds"], rows))
    w("")
    w("**f_c** (f50 searches): mu_s from Eq:fc with the static Pi of the same (phi0, H); R = f_c H/(phi0 - phi_c).\n")
    w(table(["sweep", "phi0", "H", "state", "f_c (95 %)", "runs/seeds", "w", "mu_s (95 %)", "R, phi_c(H)", "R, phi_c_inf",
             "particle-steps"],
            [[r["name"], fmt(r["phi0"]), fmt(r["H"]), r["state"], f"{fmt(r['f_c'])} ({interval(r['low'], r['high'])})",
              f"{r['runs']}/{r['seeds']}", fmt(r["w"], 2),
              f"{r['mu_s']:.3f} ({r['mu_low']:.3f}–{r['mu_high']:.3f})" if r.get("mu_s") else "–",
              f"{r['R_H'][0]:.3g} ({r['R_H'][1]:.3g}–{r['R_H'][2]:.3g})" if r.get("R_H") else "–",
              f"{r['R_inf'][0]:.3g} ({r['R_inf'][1]:.3g}–{r['R_inf'][2]:.3g})" if r.get("R_inf") else "–",
              fmt(r["particle_steps"])] for r in fc_rows]))
    w("")
    w("**Slip** (every flowing run of the Q(f) grids; u(z) in bins of d0; u_1, u_2: the bins next to the "
      "plates, i.e. the first and second layers of mobile disks; u_w = 1.5 u_1 - 0.5 u_2, the velocity at the "
      "plates' line; U_M: the mean u of the central fifth; "
      "sheared bins: bins per side with u < 0.95 U_M; Eq:u's layer l = H (f/f_c - 1)/2):\n")
    w(table(["phi0", "H", "f", "f/f_c", "status", "u_w/U_M", "u_1/U_M", "u_2/U_M", "u_3/U_M", "sheared bins", "Eq:u l", "job"],
            [[fmt(p["phi0"]), fmt(p["H"]), fmt(p["f"]), fmt(p.get("f_over_fc")) + ("" if p["fc_final"] or not p.get("f_over_fc") else " (interim f_c)"), p["status"], f"{p['slip']:.2f}",
              f"{p['u1_over_U_M']:.2f}",
              f"{p['u2_over_U_M']:.2f}", f"{p['u3_over_U_M']:.2f}", fmt(p["sheared_bins_per_side"]),
              fmt(p["H"] * (p["f_over_fc"] - 1) / 2) if p.get("f_over_fc") else "–", p["job_id"]] for p in slips]))
    w("")
    if thresholds:
        w("**Q_th/4 and 4 Q_th** (`thresholds.json`): " + thresholds["rule"] + "\n")

        def refit(t, name):
            fit = t.get(name) or {}
            return f"{fmt(fit['f_c'])} ({interval(fit['ci_low'], fit['ci_high'])})" if fit.get("ok") else "–"

        def counts(t, name):
            return f"{t['changed_side'][name]} / {t['left_out'][name]}"

        w(table(["sweep", "phi0", "H", "f_50 at Q_th (95 %)", "f_50 at Q_th/4 (95 %)", "changed / left out",
                 "f_50 at 4 Q_th (95 %)", "changed / left out"],
                [[t["sweep"], fmt(t["phi0"]), fmt(t["H"]), refit(t, "Q_th"), refit(t, "Q_th/4"), counts(t, "Q_th/4"),
                  refit(t, "4 Q_th"), counts(t, "4 Q_th")] for t in thresholds["series"]]))
        w("")

    w("## What ran, what it cost, and what H >= 200 would cost\n")
    rows, total = [], 0
    for entry in run.index:
        sweep = load(args.out, f"{slug(entry)}.sweep.json") or {}
        counts = sweep.get("counts", {})
        steps = sweep.get("particle_steps_done") or 0
        total += steps
        req = entry["request"]
        rows.append([f"`{entry['file']}`", ", ".join(fmt(p) for p in req["phi0"]), ", ".join(fmt(h) for h in req["H"]),
                     entry["role"], f"{counts.get('done', 0)}/{counts.get('total', 0)}", counts.get("failed", 0), f"{steps:.3g}"])
    w(table(["sweep file", "phi0", "H", "role", "done/total", "failed", "particle-steps"], rows))
    unfinished = []
    for entry in run.index:
        sweep = load(args.out, f"{slug(entry)}.sweep.json") or {}
        counts = sweep.get("counts", {})
        live = counts.get("queued", 0) + counts.get("running", 0)
        if live:
            unfinished.append(f"`{entry['file']}` ({live} jobs queued or running)")
    for r in fc_rows:
        if r["state"] not in FINISHED:
            unfinished.append(f"the f50 series ({fmt(r['phi0'])}, {fmt(r['H'])}) of `{r['name']}` ({r['state']}, {r['runs']} runs)")
    if unfinished:
        w("\n**Not finished when this page was written** (their rows above are partial or absent; "
          "`scripts/reproduce` continues them from the store): " + "; ".join(unfinished) + ".")
    points, fit, rate = cost_rows(run, fc_rows, costs)
    w(f"\nIn all {total:.3g} particle-steps" + (f"; median rate {rate:.3g} particle-steps/s per worker process "
                                               "(each job's own, on this machine under its load)" if rate else "") + ".\n")
    if fit and rate:
        a, b = fit
        w(f"An f50 series cost (this run, L = 50): " + ", ".join(f"{c:.3g} at H = {h:g}" for h, c in points)
          + f"; a power law through them: {a:.3g} H^{b:.2f} (this page's fit). At the paper's L = 200 (4x the disks "
          "of L = 50 at the same H, so 4x the particle-steps per run) one series would cost:\n")
        w(table(["H", "particle-steps per f50 series", "core-hours at the rate above", "5 phi0 (sweeps/paper)"],
                [[h, f"{4 * a * h ** b:.2g}", f"{4 * a * h ** b / rate / 3600:.0f}", f"{5 * 4 * a * h ** b / rate / 3600:.0f}"]
                 for h in (200, 300, 400)]))
        w("\nThe claims marked \"needs H >= 200\" are decided by such runs: phi_c(200-400) needs only static "
          "pressure jobs (minutes each); the no-slip claim needs flowing runs at f/f_c <= 2 at H = 400.\n")
    w("## Plots\n")
    captions = {"pressure": "static Pi against phi0 per H with the API's fitted curves",
                "profile": "u(z) of the grid's runs (the slip rows above)", "collapse": "the Q collapse"}
    for plot in (load(args.out, "plots.json") or {"plots": []})["plots"]:
        if plot["ok"] and os.path.exists(os.path.join(args.plots, plot["file"])):
            kind = next((k for k in captions if k in plot["file"]), "plot")
            w(f"![{plot['file']}]({plots_rel}/{plot['file']})\n")
            w(f"*{plot['file']}: {captions.get(kind, kind)}.* `{plot['command']}`\n")
    os.makedirs(page_dir, exist_ok=True)
    with open(args.page, "w", encoding="utf-8") as f:
        f.write("\n".join(md).rstrip() + "\n")
    print(f"  wrote {args.page}")


if __name__ == "__main__":
    main()
