#!/usr/bin/env python3
"""B of Pi = B (phi0 - phi_c) (Lim:Pi) per H under the variants of issue 31 item 3.

Input: a CSV with columns H, phi0, seed, P_plate and optionally P_virial (one row per static job).
Rules, fixed before the fits were run:
  - a phi0 level enters when every seed there is jammed (P > P_th = 1e-5; partly jammed levels
    are the finite-size rounding, not Lim:Pi);
  - "linear all":    least squares P = B (phi0 - phi_c) over every entering level (the server's fit);
  - "linear near":   the same over the levels with phi0 - phi_c(linear all) <= 0.02;
  - "quadratic":     P = B x + C x^2, x = phi0 - phi_c, phi_c free: B is the slope at phi_c,
                     the limit Lim:Pi states;
  - variants: phi0 counted over H - 1 (phi0' = phi0 H / (H - 1), the plates' excluded layer),
    and the virial pressure (Appendix A's formula) instead of the plate pressure;
  - intervals: 95 % residual bootstrap (400 redraws of the fit's residuals onto the fitted curve).
Standard library only. Usage: pressure_slope.py points.csv [more.csv ...] > table.txt
The page (report.py) reads B and phi_c from the API (server/analysis pressure_fit, the same quadratic
rule with Fieller and delta-method intervals); this script stays the record's tool for the variants.
"""
import csv
import collections
import random
import sys

P_TH = 1e-5


def solve(A, b):
    """Least squares via the normal equations (2 or 3 unknowns)."""
    n = len(A[0])
    M = [[sum(r[i] * r[j] for r in A) for j in range(n)] for i in range(n)]
    v = [sum(r[i] * y for r, y in zip(A, b)) for i in range(n)]
    for i in range(n):  # Gauss-Jordan
        p = max(range(i, n), key=lambda k: abs(M[k][i]))
        M[i], M[p], v[i], v[p] = M[p], M[i], v[p], v[i]
        for k in range(n):
            if k != i:
                q = M[k][i] / M[i][i]
                M[k] = [a - q * c for a, c in zip(M[k], M[i])]
                v[k] -= q * v[i]
    return [v[i] / M[i][i] for i in range(n)]


def fit_linear(points):
    """P = a + s phi0 -> B = s, phi_c = -a/s."""
    a, s = solve([[1.0, p] for p, _ in points], [P for _, P in points])
    return s, -a / s


def fit_quadratic(points):
    """P = B x + C x^2 with x = phi0 - phi_c: a cubic-free form P = a + b phi0 + c phi0^2;
    phi_c is the root of a + b phi + c phi^2 nearest the lowest level, B the slope there."""
    a, b, c = solve([[1.0, p, p * p] for p, _ in points], [P for _, P in points])
    lowest = min(p for p, _ in points)
    if abs(c) < 1e-12:
        phi_c = -a / b
    else:
        d = max(b * b - 4 * a * c, 0.0) ** 0.5
        roots = [(-b - d) / (2 * c), (-b + d) / (2 * c)]
        phi_c = min(roots, key=lambda r: abs(r - lowest))
    return b + 2 * c * phi_c, phi_c


def entering(levels):
    return {p: v for p, v in levels.items() if all(P > P_TH for P in v)}


def estimate(levels, model):
    pts = [(p, P) for p, v in entering(levels).items() for P in v]
    if len({p for p, _ in pts}) < 3:
        return None
    if model == "linear all":
        return fit_linear(pts)
    if model == "linear near":
        _, phi_c = fit_linear(pts)
        near = [(p, P) for p, P in pts if p - phi_c <= 0.02]
        if len({p for p, _ in near}) < 2:
            return None
        return fit_linear(near)
    return fit_quadratic(pts)


def predict(points, model):
    """The fitted P at each point's phi0 under model (for the residual bootstrap)."""
    pts = list(points)
    if model == "quadratic":
        a, b, c = solve([[1.0, p, p * p] for p, _ in pts], [P for _, P in pts])
        return [a + b * p + c * p * p for p, _ in pts], 3
    if model == "linear near":
        _, phi_c = fit_linear(pts)
        pts = [(p, P) for p, P in pts if p - phi_c <= 0.02]
    a, s = solve([[1.0, p] for p, _ in pts], [P for _, P in pts])
    return [a + s * p for p, _ in pts], 2


def bootstrap(levels, model, rng, n=400):
    """95 % percentile interval of (B, phi_c) by a residual bootstrap: the fit's residuals over the
    entering points, scaled by sqrt(n/(n - parameters)), redrawn onto the fitted curve. (Resampling
    the 3 seeds of each level alone gives intervals that miss the truth too often.)"""
    pts = [(p, P) for p, v in entering(levels).items() for P in v]
    if model == "linear near":
        _, phi_c = fit_linear(pts)
        pts = [(p, P) for p, P in pts if p - phi_c <= 0.02]
    fitted, k = predict(pts, "linear all" if model == "linear near" else model)
    if len(pts) <= k:
        return (None, None), (None, None)
    scale = (len(pts) / (len(pts) - k)) ** 0.5
    residuals = [(P - f) * scale for (_, P), f in zip(pts, fitted)]
    out = []
    for _ in range(n):
        sample = collections.defaultdict(list)
        for (p, _), f in zip(pts, fitted):
            sample[p].append(f + rng.choice(residuals))
        if model == "linear near":  # the window stays the one the data chose
            e = fit_linear([(p, P) for p, v in sample.items() for P in v])
        else:
            e = estimate(sample, model)
        if e:
            out.append(e)
    if not out:
        return (None, None), (None, None)
    Bs = sorted(b for b, _ in out)
    pcs = sorted(c for _, c in out)
    q = lambda xs, f: xs[min(len(xs) - 1, int(f * len(xs)))]
    return (q(Bs, 0.025), q(Bs, 0.975)), (q(pcs, 0.025), q(pcs, 0.975))


def slope_at_phi_c(points, seed=31):
    """The page's B: [(phi0, P)] of one H -> {B, B_low, B_high, phi_c, phi_c_low, phi_c_high, levels,
    B_linear, B_linear_low, B_linear_high} by the quadratic and the linear-all rules, or None."""
    levels = collections.defaultdict(list)
    for phi0, P in points:
        levels[round(phi0, 6)].append(P)
    quad, lin = estimate(levels, "quadratic"), estimate(levels, "linear all")
    if not quad or not lin:
        return None
    rng = random.Random(seed)
    (bl, bh), (cl, ch) = bootstrap(levels, "quadratic", rng)
    (ll, lh), _ = bootstrap(levels, "linear all", rng)
    return {"B": quad[0], "B_low": bl, "B_high": bh, "phi_c": quad[1], "phi_c_low": cl, "phi_c_high": ch,
            "levels": len(entering(levels)), "B_linear": lin[0], "B_linear_low": ll, "B_linear_high": lh}


def main():
    rows = []
    for path in sys.argv[1:]:
        with open(path) as f:
            for r in csv.DictReader(f):
                r["source"] = path
                rows.append(r)
    rng = random.Random(31)
    print("source  H  pressure  phi0_over  model  levels  B  B_95  phi_c  phi_c_95")
    for source in sorted({r["source"] for r in rows}):
        for H in sorted({float(r["H"]) for r in rows if r["source"] == source}):
            for pressure in ("P_plate", "P_virial"):
                sel = [r for r in rows if r["source"] == source and float(r["H"]) == H and r.get(pressure)]
                if not sel:
                    continue
                for over in ("H", "H-1"):
                    scale = H / (H - 1) if over == "H-1" else 1.0
                    levels = collections.defaultdict(list)
                    for r in sel:
                        levels[round(float(r["phi0"]) * scale, 6)].append(float(r[pressure]))
                    for model in ("linear all", "linear near", "quadratic"):
                        e = estimate(levels, model)
                        if not e:
                            print(f"{source}  {H:g}  {pressure}  {over}  {model}  -  (too few levels)")
                            continue
                        (bl, bh), (cl, ch) = bootstrap(levels, model, rng)
                        print(f"{source}  {H:g}  {pressure}  {over}  {model}  {len(entering(levels))}  "
                              f"{e[0]:.3f}  {bl:.3f}-{bh:.3f}  {e[1]:.4f}  {cl:.4f}-{ch:.4f}")


if __name__ == "__main__":
    main()
