-- 009_job_kind_query: a job kind of its own for the points of one interactive query (a powder query, the
-- misses of a batch, a critical-velocity search). Until now such a job was a 'map' row at priority 0 told
-- apart by its spec; 'map' now means a precomputed grid (background priority) and nothing else. SQLite
-- cannot change a CHECK constraint in place, so the table is copied (rowids kept: newest-first listings
-- break ties on rowid) and its indexes made again. A query job's spec holds "points" (core/jobs.c).
CREATE TABLE jobs_009 (
    id          TEXT    PRIMARY KEY,
    kind        TEXT    NOT NULL CHECK (kind IN ('point', 'map', 'query')),
    priority    INTEGER NOT NULL,
    state       TEXT    NOT NULL CHECK (state IN ('queued', 'running', 'done', 'failed', 'canceled')),
    spec        TEXT    NOT NULL,
    total       INTEGER NOT NULL,
    done        INTEGER NOT NULL DEFAULT 0,
    failed      INTEGER NOT NULL DEFAULT 0,
    error       TEXT,
    created_at  TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    updated_at  TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    grid        TEXT,
    owner       TEXT,
    lease_until REAL
) STRICT;
INSERT INTO jobs_009(rowid, id, kind, priority, state, spec, total, done, failed, error, created_at, updated_at,
                     grid, owner, lease_until)
SELECT rowid, id,
       CASE WHEN kind = 'map' AND priority = 0 AND json_valid(spec)
            THEN CASE WHEN json_type(spec, '$.points') = 'array' THEN 'query' ELSE kind END
            ELSE kind END,
       priority, state, spec, total, done, failed, error, created_at, updated_at, grid, owner, lease_until
  FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_009 RENAME TO jobs;
CREATE INDEX jobs_by_state ON jobs(state, created_at);
CREATE INDEX jobs_by_kind ON jobs(kind, created_at);
CREATE INDEX jobs_by_grid ON jobs(grid, created_at) WHERE grid IS NOT NULL;
CREATE INDEX jobs_by_owner ON jobs(owner, state);
