-- 007_leases: several daemons on one file (issue 15: D6). A job is owned by the instance that accepted or
-- claimed it ("host:pid:random") until lease_until (Unix seconds), renewed while the owner lives; an
-- instance claims only unfinished jobs whose lease ran out or whose owner process is gone. claims holds the
-- point being solved right now and by whom, so a key is solved once however many daemons are asked for it.
ALTER TABLE jobs ADD COLUMN owner TEXT;
ALTER TABLE jobs ADD COLUMN lease_until REAL;
CREATE INDEX jobs_by_owner ON jobs(owner, state);
CREATE TABLE claims (
    key         TEXT PRIMARY KEY,
    owner       TEXT NOT NULL,
    lease_until REAL NOT NULL
) STRICT;
