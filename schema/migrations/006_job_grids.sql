-- 006_job_grids: GET /v1/maps finds the newest map job of a grid (substrate, versions, mesh, process
-- settings) through an index on one column instead of reading the spec of every 'map' row (powder query
-- jobs are 'map' rows too and outnumber grids by far). grid is NULL for point and powder jobs.
ALTER TABLE jobs ADD COLUMN grid TEXT;
UPDATE jobs SET grid = json_array(json_extract(spec, '$.key.substrate'), json_extract(spec, '$.key.material_version'),
                                  json_extract(spec, '$.key.solver_version'), json_extract(spec, '$.key.mesh'),
                                  json_extract(spec, '$.process'))
 WHERE kind = 'map' AND json_extract(spec, '$.kind') IS NOT 'powder'
   AND (json_type(spec, '$.velocities_m_s') = 'array' OR json_extract(spec, '$.process') IS NOT NULL);
CREATE INDEX jobs_by_grid ON jobs(grid, created_at) WHERE grid IS NOT NULL;
