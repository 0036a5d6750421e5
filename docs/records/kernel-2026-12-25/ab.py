import json, subprocess, statistics, sys, os
old, new = sys.argv[1], sys.argv[2]
cases = [("build/vs-lammps/state-100x100.data", 0.05/100, 600), ("build/vs-lammps/state-200x400.data", 0.05/400, 150)]
rounds = int(sys.argv[3])
for data, f, steps in cases:
    rates = {"old": [], "new": []}
    for r in range(rounds):
        for name, exe in (("old", old), ("new", new)) if r % 2 == 0 else (("new", new), ("old", old)):
            out = json.loads(subprocess.run([exe, "run", data, repr(f), str(steps), "1"], capture_output=True, text=True, check=True).stdout)
            rates[name].append((out["particle_steps_per_s"], out["mobile"] * steps / out["cpu_seconds"]))
    for k in (0, 1):
        bo = max(x[k] for x in rates["old"]); bn = max(x[k] for x in rates["new"])
        ratios = [n[k] / o[k] for o, n in zip(rates["old"], rates["new"])]
        print(f"{os.path.basename(data)} {'wall' if k == 0 else 'per CPU-s'}: best old {bo:.4g}, best new {bn:.4g}, new/old of bests {bn/bo:.3f}, median round ratio {statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}); load {os.getloadavg()[0]:.2f}")
