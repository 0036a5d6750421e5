#!/usr/bin/env python3
"""The recorded real runs of (0.85, 50, 50) re-estimated with the prior's floor on w at 0.01 and 0.04.

Reads docs/records/f50-real-2026-12-25/ (the reference design and every search's runs; the ci 0.1
search of search0-ci0.1-fc.json that missed) and prints each interval under both priors, and
whether it holds the reference's f_50. The runs are the same; a search run under the 0.04 floor
would have placed more runs where its interval was still wider than its ci.

    python3 docs/records/f50-early-stop-2026-12-25/real.py build/bench/f50_estimate > real.txt
"""
import json, os, subprocess, sys

estimator = sys.argv[1] if len(sys.argv) > 1 else 'build/bench/f50_estimate'
real = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'f50-real-2026-12-25')


def estimate(lines, w_low):
    out = subprocess.run([estimator, '--w-low', str(w_low)], input='\n'.join(lines) + '\n', capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout)


rows = [json.loads(l) for l in open(os.path.join(real, 'results.jsonl'))]
fc_json = json.load(open(os.path.join(real, 'search0-ci0.1-fc.json')))
searches = [(d['k'], d['ci'], [(r['f'], r['seed'], r['side'] == 'above') for r in d['samples']]) for d in rows[1:]]
first = fc_json['search']['series'][0]['samples']
searches.insert(0, ('ci0.1-first', 0.1, [(r['f'], r['seed'], r['side'] == 'above') for r in first]))
reference = ['%r %d %d' % (r['f'], r['seed'], r['flows']) for r in rows[0]['runs']]
ref_fc = {}
for w_low in (0.01, 0.04):
    e = estimate(reference, w_low)
    ref_fc[w_low] = e['f_c']
    print('reference (64 runs), w_low %.2f: f_50 %.4g (95 %%: %.4g to %.4g), w %.3g' % (
        w_low, e['f_c'], e['ci_low'], e['ci_high'], e['w']))
print('%-12s %-4s %-5s %-44s %-44s' % ('search', 'ci', 'runs', 'w_low 0.01', 'w_low 0.04'))
for k, ci, runs in searches:
    cells = []
    for w_low in (0.01, 0.04):
        e = estimate(['%r %d %d' % r for r in runs], w_low)
        holds = e['ci_low'] <= ref_fc[w_low] <= e['ci_high']
        cells.append('%.3g-%.3g hw %.3f%s w %.3g %s' % (e['ci_low'], e['ci_high'], e['half_width'],
                                                      '*' if e['half_width'] > ci else ' ', e['w'],
                                                      'holds' if holds else 'MISSES'))
    print('%-12s %-4.1f %-5d %-44s %-44s' % (k, ci, len(runs), cells[0], cells[1]))
print('(* : the half-width exceeds the search\'s ci: under that prior the search would have run on)')
