-- The job store's schema (jamflow_store embeds this file and applies it at open).
--
-- Migrations are numbered blocks, each starting with a line "-- migration N". At open, every
-- block with N greater than PRAGMA user_version runs in one transaction, which then sets
-- user_version = N. Never edit a released block: append a new one.
--
-- Times are Unix epoch seconds (REAL). JSON columns hold compact JSON text.

-- migration 1
CREATE TABLE workers (
  id          INTEGER PRIMARY KEY,
  host        TEXT    NOT NULL,
  pid         INTEGER NOT NULL,
  started_at  REAL    NOT NULL,
  last_seen   REAL    NOT NULL,
  stopped_at  REAL
);

CREATE TABLE sweeps (
  id            INTEGER PRIMARY KEY,
  name          TEXT    NOT NULL,
  request_json  TEXT    NOT NULL,
  priority      INTEGER NOT NULL DEFAULT 0,
  created_at    REAL    NOT NULL,
  cancelled_at  REAL
);

-- Scenes that differ only in f, the stop rule and max_time share one preparation.
-- relaxed_plate_pressure is the family's Pi(phi0): the plate pressure of the FIRE-relaxed
-- state at f = 0 (result field relaxed.plate_pressure).
CREATE TABLE families (
  family_hash                 TEXT PRIMARY KEY,
  family_text                 TEXT NOT NULL,
  phi0                        REAL NOT NULL,
  H                           REAL NOT NULL,
  prepared_path               TEXT,
  preparing_worker            INTEGER REFERENCES workers(id),
  preparing_until             REAL,
  relaxed_plate_pressure      REAL,
  preparation_particle_steps  INTEGER,
  created_at                  REAL NOT NULL
);

-- One row per distinct canonical scene (hash = jamflow::scene_hash).
CREATE TABLE jobs (
  id                INTEGER PRIMARY KEY,
  hash              TEXT    NOT NULL UNIQUE,
  family_hash       TEXT    NOT NULL,
  scene_json        TEXT    NOT NULL,
  state             TEXT    NOT NULL DEFAULT 'queued'
                    CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  priority          INTEGER NOT NULL DEFAULT 0,
  attempts          INTEGER NOT NULL DEFAULT 0,
  max_attempts      INTEGER NOT NULL DEFAULT 3,
  owner             INTEGER REFERENCES workers(id),
  lease_token       TEXT,
  lease_expires_at  REAL,
  stop_requested    INTEGER NOT NULL DEFAULT 0,
  progress_json     TEXT    NOT NULL DEFAULT '{}',
  last_error        TEXT    NOT NULL DEFAULT '',
  particle_steps    INTEGER,
  created_at        REAL    NOT NULL,
  updated_at        REAL    NOT NULL,
  CHECK ((state = 'running') = (lease_token IS NOT NULL))
);
CREATE INDEX jobs_by_claim_order ON jobs (state, priority DESC, id);
CREATE INDEX jobs_by_lease_expiry ON jobs (state, lease_expires_at);
CREATE INDEX jobs_by_family ON jobs (family_hash);

CREATE TABLE sweep_jobs (
  sweep_id  INTEGER NOT NULL REFERENCES sweeps(id),
  job_id    INTEGER NOT NULL REFERENCES jobs(id),
  position  INTEGER NOT NULL,  -- index of the scene's first occurrence in the request
  PRIMARY KEY (sweep_id, job_id)
);
CREATE INDEX sweep_jobs_by_job ON sweep_jobs (job_id);

-- kind 'scene': a job's result document (schema/result.schema.json). status is its "status".
CREATE TABLE results (
  job_id       INTEGER PRIMARY KEY REFERENCES jobs(id),
  kind         TEXT NOT NULL DEFAULT 'scene',
  status       TEXT NOT NULL,
  result_json  TEXT NOT NULL,
  created_at   REAL NOT NULL
);

-- Every state change (from_state -> to_state) and every note, with time, reason and worker.
CREATE TABLE job_events (
  id          INTEGER PRIMARY KEY,
  job_id      INTEGER NOT NULL REFERENCES jobs(id),
  at          REAL    NOT NULL,
  from_state  TEXT,
  to_state    TEXT,
  reason      TEXT    NOT NULL,
  worker_id   INTEGER REFERENCES workers(id)
);
CREATE INDEX job_events_by_job ON job_events (job_id, id);

-- migration 2
-- Physics versions (jamflow::k_physics_version) and XXH3-128 identities. A job made from now on
-- has hash = XXH3-128 of its canonical text, which names its physics version, and the version in
-- physics_version; the store compares the stored canonical text on every hash match. Rows from
-- schema 1 keep their text, their (FNV-1a) hash and every result, with physics_version NULL:
-- "pre-versioning", made before the physics was versioned, so no build can vouch for which
-- physics made them. They stay readable through their sweeps and are never reused by a new
-- submission (whose identity names its version, so it hashes differently); a queued one is still
-- run by any worker, and its result is labelled with that worker's version (docs/queue.md).
ALTER TABLE jobs ADD COLUMN physics_version INTEGER;
-- The physics version that computed the result (its provenance.physics_version); NULL for a
-- result from before physics versions.
ALTER TABLE results ADD COLUMN physics_version INTEGER;

-- migration 3
-- An fc_search's child sweeps name their parent in their request ("fc_search_parent", an
-- integer). Indexed on that expression (the store's queries spell it exactly so), so a group's
-- children are found without reading every sweep's request.
CREATE INDEX sweeps_by_parent ON sweeps ((CASE WHEN json_valid(request_json) THEN (CASE WHEN json_type(request_json, '$.fc_search_parent') = 'integer' THEN json_extract(request_json, '$.fc_search_parent') END) END));

-- migration 4
-- The parent of an fc_search's child sweep is a column, which the f_c search's driver sets when it
-- submits a round: the store reads no request JSON. Filled once here from the "fc_search_parent"
-- that the requests of schema 3 named it in (of a child whose parent is an fc_search, as the
-- store counted them then); the expression index gives way to one on the column.
ALTER TABLE sweeps ADD COLUMN parent_id INTEGER REFERENCES sweeps(id);
UPDATE sweeps SET parent_id = (SELECT p.id FROM sweeps p WHERE p.id = (CASE WHEN json_valid(sweeps.request_json) THEN (CASE WHEN json_type(sweeps.request_json, '$.fc_search_parent') = 'integer' THEN json_extract(sweeps.request_json, '$.fc_search_parent') END) END) AND (CASE WHEN json_valid(p.request_json) THEN json_type(p.request_json, '$.fc_search') END) IS NOT NULL);
DROP INDEX sweeps_by_parent;
CREATE INDEX sweeps_by_parent_id ON sweeps (parent_id);
