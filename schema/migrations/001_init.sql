-- 001_init: bookkeeping. Each file in schema/migrations/ is applied once, in order, inside one
-- transaction, and PRAGMA user_version is set to its number (core/db.c).
CREATE TABLE IF NOT EXISTS meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
) STRICT;
INSERT OR IGNORE INTO meta(key, value) VALUES ('created_at', strftime('%Y-%m-%dT%H:%M:%SZ', 'now'));
