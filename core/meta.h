/* meta.h — the database's own records (schema/migrations/001_init.sql, 004_material_sets.sql): whether the
 * first start's seeding has run, and the material sets this binary served. Part of the store (cache.h). */
#ifndef PD_META_H
#define PD_META_H
#include "cache.h"

/* *seeded = 1 when the first start's seeding was recorded (the 'seeded' row of meta). */
pd_status pd_meta_seeded(pd_cache *c, int *seeded, pd_error *err);
/* Record that the seeding ran (now, UTC); a second call keeps the first time. */
pd_status pd_meta_mark_seeded(pd_cache *c, pd_error *err);
/* Record a material set (id, version, its JSON text) unless that id and version are recorded already. */
pd_status pd_meta_record_material_set(pd_cache *c, const char *id, const char *version, const char *json,
                                      pd_error *err);

#endif
