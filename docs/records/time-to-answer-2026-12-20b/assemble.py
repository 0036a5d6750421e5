#!/usr/bin/env python3
"""Assembles results.jsonl here (docs/records/time-to-answer-notebook/notebook.md, "The closing round's full answer and
lent cores"). Run from the repository root on the machine that holds var/:

    python3 docs/records/time-to-answer-2026-12-20b/assemble.py
    bench/time-to-answer --var docs/records/time-to-answer-2026-12-20b --table --classifier

Sources:
  docs/records/time-to-answer-2026-12-20/   (b), and its (c) recorded here as (c0): the search
                                            and worker of 51560df
  var/tta-lend                              (c) of c999f8d (the closing round with stop_on
                                            "below", core lending), frozen binaries in
                                            var/bin-lend, one search at a time on 2 workers:
      bench/time-to-answer --build var/bin-lend --var var/tta-lend --scenes 0.85,100,100 --seeds 3 --methods c
      var/tta-lend/run-rest.sh   (the other rows, in this order: 0.86,100,100 seeds 2,1,3;
                                  0.85,100,100 seeds 1,2; 0.85,50,50 seeds 1,2,3)
"""
import json
import os
import shutil

HERE = os.path.dirname(os.path.abspath(__file__))
BEFORE = os.path.join(os.path.dirname(HERE), "time-to-answer-2026-12-20")


def rows(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


out = [r for r in rows(os.path.join(BEFORE, "results.jsonl")) if r["method"] == "b"]
out += [dict(r, method="c0") for r in rows(os.path.join(BEFORE, "results.jsonl")) if r["method"] == "c"]
out += [r for r in rows("var/tta-lend/results.jsonl") if r["method"] == "c"]
with open(os.path.join(HERE, "results.jsonl"), "w") as f:
    for r in out:
        f.write(json.dumps(r) + "\n")
shutil.copyfile(os.path.join(BEFORE, "grid.jsonl"), os.path.join(HERE, "grid.jsonl"))
print(f"{len(out)} rows")
