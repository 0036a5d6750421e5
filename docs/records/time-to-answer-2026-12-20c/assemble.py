#!/usr/bin/env python3
"""How results.jsonl and ulp.jsonl here were put together (run from the repository root).

results.jsonl
  (b) and (c): the rows of docs/records/time-to-answer-2026-12-20b/results.jsonl with those
      methods ((c) there is bisection with the closing round's stop_on and lent cores, the
      default search now);
  (ci): (c) with placement "interpolate", run on AMD EPYC (family 26 model 2, Zen 5), 2 cores,
      one search at a time, nothing else running but the bench, with binaries frozen from the
      commit that made placement "bisect" the default (var/bin-interp), into a store seeded
      with the (b) and (c) rows above:
        bench/time-to-answer --build var/bin-interp --var var/tta-interp \\
            --scenes 0.85,50,50 0.85,100,100 0.86,100,100 --seeds 1,2,3 --methods ci
ulp.jsonl
  (b)'s bracket ends at H = 50 rerun with f moved up by 1, 2 and 3 units in the last place
  (the same binaries, (b)'s rule, the default steady rule):
        bench/time-to-answer --build var/bin-interp --var var/tta-interp \\
            --scenes 0.85,50,50 --seeds 1,2,3 --methods ci --ulp 3
  and at (0.85, 100, 100) with f moved up by 1 unit (2026-12-22 about 10:25-10:52 UTC, beside a
  fresh-clone .ci/run for its first 25 minutes: timing-independent):
        bench/time-to-answer --build var/bin-interp --var var/tta-interp \
            --scenes 0.85,100,100 --seeds 1,2,3 --methods ci --ulp 1
"""
import json

OUT = "docs/records/time-to-answer-2026-12-20c"
with open(f"{OUT}/results.jsonl", "w") as out:
    for line in open("docs/records/time-to-answer-2026-12-20b/results.jsonl"):
        if json.loads(line)["method"] in ("b", "c"):
            out.write(line if line.endswith("\n") else line + "\n")
    for line in open("var/tta-interp/results.jsonl"):
        if json.loads(line)["method"] == "ci":
            out.write(line if line.endswith("\n") else line + "\n")
with open(f"{OUT}/ulp.jsonl", "w") as out:
    for line in open("var/tta-interp/ulp.jsonl"):
        out.write(line)
