/* seed.h — putting a finished map job into a test's store: the grid the store's interpolation box comes from
 * (jobs.h pd_job_map_grids), for tests that seed results by hand and want them interpolated like a map. */
#ifndef PD_TEST_SEED_H
#define PD_TEST_SEED_H
#include <stddef.h>
#include "cache.h"

/* Insert a done map job (kind map, every point done) over velocities vs[0..nv) m/s x densities rs[0..nr) kg/m3
 * x diameters ds[0..nd) nm at the substrate, versions and mesh of like. PD_OK, or the store's status. */
pd_status seed_done_map_job(pd_cache *c, const pd_cache_key *like, const long *vs, size_t nv, const long *rs, size_t nr,
                            const long *ds, size_t nd, pd_error *err);

#endif
