-- 004_material_sets: the substrate parameter sets this database has served, seeded on first start from
-- the sets compiled into the binary (schema/materials/*.json), so cached rows stay explainable.
CREATE TABLE material_sets (
    id         TEXT NOT NULL,
    version    TEXT NOT NULL,
    json       TEXT NOT NULL,
    seeded_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (id, version)
) STRICT;
