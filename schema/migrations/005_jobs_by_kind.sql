-- 005_jobs_by_kind: GET /v1/maps looks up the newest map job of a substrate; point jobs (one per miss)
-- outnumber map jobs by far, so index by kind.
CREATE INDEX jobs_by_kind ON jobs(kind, created_at);
