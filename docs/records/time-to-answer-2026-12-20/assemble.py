#!/usr/bin/env python3
"""Assembles results.jsonl here from the bench stores of 2026-12-19/20 (docs/records/time-to-answer-notebook/notebook.md,
"Confirmation of f_c"). Run from the repository root on the machine that holds var/:

    python3 docs/records/time-to-answer-2026-12-20/assemble.py
    bench/time-to-answer --var docs/records/time-to-answer-2026-12-20 --table

Sources (bench/time-to-answer --var DIR ...):
  var/tta-final        (b), and (c) before confirm_f_c, recorded here as (cu); 2026-12-19 22:40-00:25
  var/tta-h100s        (c) before confirm_f_c at H = 100 seeds 2-3 (main 5a43a78): (cu)
  var/tta-h100s-b*     (b) at H = 100 seeds 2-3
  var/tta-confirm      (c) with confirm_f_c at H = 50 seeds 1-3
  var/tta-idle         (c) with confirm_f_c at (0.85, 100, 100) seed 3 from scratch, alone on the
                       idle host (2026-12-20 02:56-03:18 UTC): its wall time is comparable
  var/tta-h100s-confirm*  (c) with confirm_f_c at H = 100 where (cu) ended on a classified f_high
                       (used where var/tta-idle has no row; the same particle-steps):
                       a copy of var/tta-h100s's store, so (cu)'s finished jobs were answered
                       from it at once and only the confirmation (and what followed) ran.
Where (cu)'s f_high ran to the steady rule (a full-rule answer), the confirmation asks nothing
more and (c) runs exactly (cu)'s jobs (the search is a pure function of the results): that
(cu) row is recorded as (c) too, with a note, not rerun.
"""
import glob
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def rows(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def key(r):
    return (r["phi0"], r["H"], r["L"], r["seed"])


def f_high_full(r):
    return any(j["f"] == r["f_high"] and j["stop_reason"] != "classified" for j in r["jobs_detail"])


out = []
unconfirmed = [r for r in rows("var/tta-final/results.jsonl") + rows("var/tta-h100s/results.jsonl") if r["method"] == "c"]
confirmed = [r for d in ("var/tta-confirm", "var/tta-idle") for r in rows(d + "/results.jsonl") if r["method"] == "c"]
for d in sorted(glob.glob("var/tta-h100s-confirm*")):
    for r in rows(d + "/results.jsonl"):
        if r["method"] != "c" or key(r) in {key(c) for c in confirmed}:
            continue
        # Only the confirmation ran here; the wall time of the search is (cu)'s plus it.
        cu = next(u for u in unconfirmed if key(u) == key(r))
        confirmed.append(dict(r, wall_seconds=cu["wall_seconds"] + r["wall_seconds"],
                              note=f"(cu)'s jobs answered from a copy of its store; wall seconds: (cu)'s "
                                   f"{cu['wall_seconds']:.0f} + the confirmation's {r['wall_seconds']:.0f}"))
confirmed_keys = {key(r) for r in confirmed}
out += confirmed
for r in unconfirmed:
    out.append(dict(r, method="cu"))
    if key(r) not in confirmed_keys and f_high_full(r):
        out.append(dict(r, method="c", note="the (cu) run: its f_high ran to a full rule, so confirm_f_c asks "
                                             "nothing more and (c) runs the same jobs; not rerun"))
out += [r for r in rows("var/tta-final/results.jsonl") if r["method"] == "b"]
for d in sorted(glob.glob("var/tta-h100s-b*")):
    out += [r for r in rows(d + "/results.jsonl") if r["method"] == "b"]
with open(os.path.join(HERE, "results.jsonl"), "w") as f:
    for r in out:
        f.write(json.dumps(r) + "\n")
print(f"{len(out)} rows")
