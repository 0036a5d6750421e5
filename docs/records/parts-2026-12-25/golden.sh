#!/bin/bash
# golden.sh BUILD OUTDIR : result JSON (timing and provenance stripped) and last checkpoint
# (wall-second doubles and checksum masked) of each scene on each kernel path, sha256 each.
build=$1; out=$2; mkdir -p $out
while read -r name scene; do
  echo "$scene" > $out/$name.json
  for path in generic avx2 avx512; do
    rm -f $out/$name.$path.ckpt
    JAMFLOW_KERNEL_PATH=$path nice -n 19 $build/worker/jamflow-worker run $out/$name.json --out $out/$name.$path.raw --checkpoint $out/$name.$path.ckpt --checkpoint-every 1e-9 2>/dev/null
    python3 - $out/$name.$path <<'PY'
import json, sys, hashlib
base = sys.argv[1]
d = json.load(open(base + ".raw"))
for k in ("wall_seconds", "particle_steps_per_s"): d.pop(k, None)
prov = d.pop("provenance")
d["kernel_path"] = prov["kernel_path"]
text = json.dumps(d, sort_keys=True)
open(base + ".result", "w").write(text)
c = bytearray(open(base + ".ckpt", "rb").read())
n = len(c)
c[n-52:n-36] = b"\0" * 16; c[n-8:n] = b"\0" * 8
print(base.split("/")[-1], d["status"], d["stop_reason"], d["steps"], hashlib.sha256(text.encode()).hexdigest()[:16], hashlib.sha256(bytes(c)).hexdigest()[:16])
PY
  done
done < ${3:-$(dirname "$0")/scenes.txt}
