/* seed.c — a finished map job in a test's store (seed.h). */
#include <string.h>
#include <cjson/cJSON.h>
#include "jobs.h"
#include "seed.h"

pd_status seed_done_map_job(pd_cache *c, const pd_cache_key *like, const long *vs, size_t nv, const long *rs, size_t nr,
                            const long *ds, size_t nd, pd_error *err)
{
    char *spec = pd_job_map_spec(like, vs, nv, rs, nr, ds, nd);
    if (!spec) return pd_fail(err, PD_ENOMEM, "out of memory writing a map spec");
    pd_job_row row;
    memset(&row, 0, sizeof row);
    pd_status rc = pd_job_new_id(row.id, err);
    row.kind = PD_JOB_MAP;
    row.priority = 1;
    row.state = PD_JOB_DONE;
    row.spec = spec;
    row.total = row.done = (long)(nv * nr * nd);
    if (!rc) rc = pd_job_insert(c, &row, err);
    cJSON_free(spec);
    return rc;
}
