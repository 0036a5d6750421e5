#!/usr/bin/env python3
"""Is ln Q linear in ln f near Q_th, and how noisy? The steady Q of the recorded runs.

Reads every job of docs/records/*/*.json* (a job: an object with f, Q, status), keeps one row per
distinct (phi0, H, preparation, seed, f, stop, Q), and prints for H = 50 (the f50-real reference:
64 fresh seeds, full steady rule) and H = 100 (the bisection records: 3 seeds, with replicas):
the steady runs in the window 0.3-3 Q_th, the slope of ln Q on ln f and its scatter, and whether
any run flowed steadily below Q_th (the condition under which analysis/f50_estimate uses Q).
Then f50_estimate with and without the steady Q on the H = 50 reference and on H = 100.

    python3 docs/records/f50-steady-q-2026-12-25/check.py build/bench/f50_estimate > check.txt
"""
import collections, glob, json, math, os, subprocess, sys

here = os.path.dirname(os.path.abspath(__file__))
records = os.path.dirname(here)
estimator = sys.argv[1] if len(sys.argv) > 1 else 'build/bench/f50_estimate'


def walk(o, ctx, out):
    if isinstance(o, dict):
        c = dict(ctx)
        for k in ('phi0', 'H', 'L', 'seed', 'preparation'):
            if k in o and not isinstance(o[k], (dict, list)):
                c[k] = o[k]
        if 'f' in o and isinstance(o.get('Q'), (int, float)) and 'status' in o:
            key = (c.get('phi0'), float(c.get('H') or 0), c.get('preparation') or 'default',
                   o.get('seed', c.get('seed')), o['f'], o.get('stop_reason'), round(o['Q'], 9))
            out[key] = dict(phi0=key[0], H=key[1], prep=key[2], seed=key[3], f=o['f'], stop=o.get('stop_reason'),
                            status=o['status'], Q=o['Q'], flows=o.get('flows'))
        for v in o.values():
            walk(v, c, out)
    elif isinstance(o, list):
        for v in o:
            walk(v, ctx, out)


def ols(points):
    """Common slope of y on x with an intercept per group: (slope, its standard error, residual sd, n)."""
    sxx = sxy = 0.0
    groups = [g for g in points.values() if len(g) >= 2]
    for g in groups:
        mx = sum(x for x, _ in g) / len(g); my = sum(y for _, y in g) / len(g)
        sxx += sum((x - mx) ** 2 for x, _ in g); sxy += sum((x - mx) * (y - my) for x, y in g)
    b = sxy / sxx
    ss = 0.0; n = 0
    for g in groups:
        mx = sum(x for x, _ in g) / len(g); my = sum(y for _, y in g) / len(g)
        ss += sum((y - my - b * (x - mx)) ** 2 for x, y in g); n += len(g)
    sd = math.sqrt(ss / (n - len(groups) - 1))
    return b, sd / math.sqrt(sxx), sd, n


def estimate(lines):
    out = subprocess.run([estimator], input='\n'.join(lines) + '\n', capture_output=True, text=True, check=True)
    e = json.loads(out.stdout)
    return 'f_c %.4g (95 %%: %.4g to %.4g), w %.3g, steady_Q_runs %d, Q_slope %.3g' % (
        e['f_c'], e['ci_low'], e['ci_high'], e['w'], e['steady_Q_runs'], e['Q_slope'])


rows = {}
for path in sorted(glob.glob(os.path.join(records, '*', '*.json*'))):
    with open(path) as fh:
        docs = [json.loads(l) for l in fh if l.strip()] if path.endswith('.jsonl') else [json.load(fh)]
    for d in docs:
        walk(d, {}, rows)
rows = [r for r in rows.values() if r['f'] > 0]

print('# H = 50, L = 50, phi0 0.85: the f50-real reference (8 forces x 8 fresh seeds, full steady rule)')
ref = [json.loads(l) for l in open(os.path.join(records, 'f50-real-2026-12-25', 'results.jsonl'))][0]['runs']
Q_th = 1e-4 * 50 ** 2
by_status = collections.Counter(r['status'] for r in ref)
print('runs by status:', dict(by_status))
below_steady = [r for r in ref if r['status'] == 'below_threshold']
print('runs that flowed steadily below Q_th: %d (every run below Q_th arrested)' % len(below_steady))
flowing = sorted((r['f'], r['Q'] / Q_th) for r in ref if r['status'] == 'flowing')
window = [(f, q) for f, q in flowing if q <= 3.0]
print('flowing runs: %d; steady Q/Q_th in the window [0.3, 3]: %d, of them below 1.5: %d, 1.5-2: %d, 2-3: %d' % (
    len(flowing), len(window), sum(q < 1.5 for _, q in window), sum(1.5 <= q < 2 for _, q in window),
    sum(q >= 2 for _, q in window)))
b, be, sd, n = ols({0: [(math.log(f), math.log(q)) for f, q in window]})
print('flowing in the window: d ln Q / d ln f = %.2f +- %.2f, residual sd of ln Q %.3f (%d runs, f %.3g to %.3g)' % (
    b, be, sd, n, window[0][0], window[-1][0]))
print('flowing, Q/Q_th by f: ' + '  '.join('%.4g:%.2f' % (f, q) for f, q in flowing))
lines = ['%r %d %d%s' % (r['f'], r['seed'], r['flows'],
                         ' %r' % (r['Q'] / Q_th) if r['status'] in ('flowing', 'below_threshold') else '') for r in ref]
print('f50_estimate, sides only:     ', estimate([' '.join(l.split()[:3]) for l in lines]))
print('f50_estimate, with steady Q:  ', estimate(lines))

print()
print('# H = 100, L = 100: the bisection records (one seed per search; replicas by ulp, gentle preparation)')
h100 = [r for r in rows if r['H'] == 100.0]
steady = [r for r in h100 if r['stop'] == 'steady']
print('steady runs: %d, of them below Q_th: %d (%d in [0.3, 1) Q_th)' % (
    len(steady), sum(r['status'] == 'below_threshold' for r in steady),
    sum(r['status'] == 'below_threshold' and r['Q'] >= 0.3 for r in steady)))
for phi0 in (0.85, 0.86):
    groups = collections.defaultdict(list)
    for r in steady:
        if r['phi0'] == phi0 and 0.3 <= r['Q'] <= 3.0:
            groups[(r['prep'], r['seed'])].append((math.log(r['f']), math.log(r['Q'])))
    b, be, sd, n = ols(groups)
    print('phi0 %.2f: d ln Q / d ln f = %.2f +- %.2f, residual sd of ln Q at one seed %.3f '
          '(%d runs, %d seeds x preparations)' % (phi0, b, be, sd, n, len(groups)))
    for key, g in sorted(groups.items()):
        mx = sum(x for x, _ in g) / len(g); my = sum(y for _, y in g) / len(g)
        print('  %s seed %s: Q = Q_th at f = %.4g; ' % (key[0], key[1], math.exp(mx - my / b)) +
              '  '.join('%.4g:%.2f' % (math.exp(x), math.exp(y)) for x, y in sorted(g)))
    lines = []
    sample_id = {}  # one id per (preparation, seed): its runs share a packing
    for r in h100:
        if r['phi0'] != phi0 or r['status'] not in ('flowing', 'below_threshold', 'jammed', 'unsettled'):
            continue
        if r['stop'] in ('fixed_time',):
            continue
        flows = r['status'] == 'flowing' or (r['status'] == 'unsettled' and r['Q'] > 1.0)
        q = ' %r' % r['Q'] if r['stop'] == 'steady' else ''
        lines.append('%r %d %d%s' % (r['f'], sample_id.setdefault((r['prep'], r['seed']), len(sample_id) + 1),
                                     flows, q))
    print('  f50_estimate over these runs (a seed and preparation counts once)')
    print('    sides only:    ', estimate([' '.join(l.split()[:3]) for l in lines]))
    print('    with steady Q: ', estimate(lines))
