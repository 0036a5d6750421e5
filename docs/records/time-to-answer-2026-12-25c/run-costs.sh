#!/bin/sh
# Per-run particle-steps by H and stop reason, from the store the searches ran on
# (run-costs.txt): the fixed design's cost per run at H = 100 is the steady (full-rule) rows'.
sqlite3 -header "${1:-var/tta-c/jamflow.db}" "
SELECT json_extract(j.scene_json, '$.H') AS H, json_extract(r.result_json, '$.stop_reason') AS stop_reason,
       COUNT(*) AS runs, CAST(AVG(j.particle_steps) AS INTEGER) AS mean_particle_steps,
       MIN(j.particle_steps) AS min_particle_steps, MAX(j.particle_steps) AS max_particle_steps,
       CAST(AVG(json_extract(r.result_json, '$.production_time')) AS INTEGER) AS mean_production_time
FROM jobs j JOIN results r ON r.job_id = j.id
WHERE json_extract(j.scene_json, '$.f') > 0 GROUP BY 1, 2"
