-- 002_results: the eta cache. One row per solved point, keyed on the canonical inputs (integers in SI
-- units at the stated resolutions: density 10 kg/m3 = 0.01 g/cm3, diameter 100 nm = 0.1 um, velocity
-- 1 m/s), the substrate's material set and its version, the solver model version and the mesh level.
-- A new solver or material version is a new key, so stale results are never served. docs/service.md.
CREATE TABLE results (
    substrate         TEXT    NOT NULL,
    material_version  TEXT    NOT NULL,
    solver_version    TEXT    NOT NULL,
    mesh              TEXT    NOT NULL,
    velocity_m_s      INTEGER NOT NULL,
    density_kg_m3     INTEGER NOT NULL,
    diameter_nm       INTEGER NOT NULL,
    eta                     REAL NOT NULL,
    rebound_velocity_m_s    REAL NOT NULL,
    end_reason              TEXT NOT NULL,
    max_penetration_m       REAL NOT NULL,
    crater_radius_m         REAL NOT NULL,
    eroded_volume_m3        REAL NOT NULL,
    contact_time_s          REAL NOT NULL,
    energy_drift_frac       REAL NOT NULL,
    artificial_over_internal REAL NOT NULL,
    wall_time_s             REAL NOT NULL,
    steps                   INTEGER NOT NULL,
    energy_json             TEXT NOT NULL,
    created_at              TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    PRIMARY KEY (substrate, material_version, solver_version, mesh, velocity_m_s, density_kg_m3, diameter_nm)
) STRICT, WITHOUT ROWID;
