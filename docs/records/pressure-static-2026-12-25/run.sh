#!/usr/bin/env bash
# The record's measurement: a local server and one worker process (nice) on a fresh store in a
# temporary folder, the static pressure sweep of sweep.json, then /pressure and the cost.
# Usage (from the repository root, after building build/): docs/records/pressure-static-2026-12-25/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
build=$root/build
work=$(mktemp -d /tmp/pressure-static.XXXXXX)
"$build/server/http/jamflow-server" --db "$work/jamflow.db" --data "$work/data" --bind 127.0.0.1 --port 0 \
  >"$work/server.log" 2>&1 &
server_pid=$!
trap 'kill -TERM "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  url=$(sed -n 's/^jamflow-server listening on \(http:[^ ]*\).*/\1/p' "$work/server.log" | head -n1)
  [[ -n "${url:-}" ]] && break
  sleep 0.1
done
export JAMFLOW_SERVER=$url
unset JAMFLOW_TOKEN_FILE
id=$("$build/client/jamflow" submit "$here/sweep.json")
echo "sweep $id on $url, store $work"
lscpu | sed -n 's/^Model name: *//p' >"$here/cpu.txt"
start=$(date +%s.%N)
OMP_NUM_THREADS=1 OMP_WAIT_POLICY=PASSIVE nice "$build/worker/jamflow-worker" work --db "$work/jamflow.db" \
  --data "$work/data" --procs 1 --idle-exit >"$work/worker.log" 2>&1
end=$(date +%s.%N)
echo "worker wall seconds: $(echo "$end - $start" | bc)" | tee "$here/wall.txt"
curl -s "$url/v1/sweeps/$id/pressure" >"$here/pressure.json"
curl -s "$url/v1/sweeps/$id/pressure?source=arrested" >"$here/pressure-arrested.json"
"$build/client/jamflow" pressure "$id" >"$here/pressure.txt"
python3 - "$work/jamflow.db" "$here/jobs.csv" <<'PY'
import csv, json, sqlite3, sys
db = sqlite3.connect(sys.argv[1])
rows = db.execute("SELECT j.id, j.scene_json, r.result_json FROM jobs j JOIN results r ON r.job_id = j.id ORDER BY j.id")
with open(sys.argv[2], "w", newline="") as out:
    w = csv.writer(out)
    w.writerow(["job_id", "phi0_requested", "phi0", "H", "seed", "N", "status", "steps", "fire_iterations",
                "converged", "max_force", "Pi", "particle_steps", "wall_seconds"])
    for job_id, scene, result in rows:
        s, r = json.loads(scene), json.loads(result)
        rel = r["relaxed"]
        w.writerow([job_id, s["phi0"], r["phi0"], s["H"], s["seed"], r["N"], r["status"], r["steps"], rel["iterations"],
                    rel["converged"], rel["max_force"], rel["plate_pressure"], r["particle_steps"], r["wall_seconds"]])
PY
echo "written: pressure.json pressure-arrested.json pressure.txt jobs.csv cpu.txt wall.txt"
