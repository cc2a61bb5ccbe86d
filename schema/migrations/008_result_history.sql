-- 008_result_history: the stored history of a solved result (docs/service.md, "Result histories"): the
-- energy account at a few hundred instants and the final crater profile, as one JSON text written in the
-- same transaction as the result's row in results, keyed like it. result_id is the stable id the predict
-- answer shows (a 64-bit FNV-1a hash of the cache key string, 16 hex digits) and the one
-- GET /v1/results/{id}/history looks up. Results solved before this migration have no row here.
CREATE TABLE result_history (
    substrate         TEXT    NOT NULL,
    material_version  TEXT    NOT NULL,
    solver_version    TEXT    NOT NULL,
    mesh              TEXT    NOT NULL,
    velocity_m_s      INTEGER NOT NULL,
    density_kg_m3     INTEGER NOT NULL,
    diameter_nm       INTEGER NOT NULL,
    result_id         TEXT    NOT NULL UNIQUE,
    history_json      TEXT    NOT NULL,
    created_at        TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (substrate, material_version, solver_version, mesh, velocity_m_s, density_kg_m3, diameter_nm)
) STRICT, WITHOUT ROWID;
