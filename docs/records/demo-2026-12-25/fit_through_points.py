#!/usr/bin/env python3
"""Issue 31 item 5: does each fitted pressure curve pass through its points? For every H of
/pressure (pressure.json), P_fit = B x + C x^2 at x = phi0 - phi_c against each point's P."""
import json
import os
import sys

here = os.path.dirname(os.path.abspath(__file__))
answer = json.load(open(sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "pressure.json")))
print(f"source: {answer['source']}")
print("H    phi0      P          P_fit      (P_fit - P)/P")
for s in answer["series"]:
    fit = s["fit"]
    if not fit["ok"]:
        print(f"{s['H']:<4} no fit: {fit['reason']}")
        continue
    for p in s["points"]:
        x = p["phi0"] - fit["phi_c"]
        P_fit = fit["B"] * x + (fit["C"] or 0.0) * x * x
        print(f"{s['H']:<4} {p['phi0']:.5f}  {p['P']:.4e}  {P_fit:.4e}  {(P_fit - p['P']) / p['P']:+.4f}")
c = answer["combined"]["fit"]
print(f"combined (over every H, model {c['model']}): phi_c = {c['phi_c']:.4f}, residual_rms = {c['residual_rms']:.3g}")
