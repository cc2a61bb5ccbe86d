/* shard.h — map shards: the SQLite files `polydep map --shard i/N` writes, checked and merged into one
 * cache database by `polydep merge` (docs/deploy.md section 4). Rows are read and written only through
 * the cache module (cache.h); this module adds the checks and the merge rules.
 *
 * Rules: a shard is refused when any of its rows comes from another solver model version than the one
 * given, or from another version of a material set than mv() names (NULL from mv: a substrate this
 * binary does not know, also refused). All shards go into the target in one transaction, or none. A key
 * already in the target is kept: with a deterministic solver a repeated shard brings the same result, so
 * merging twice changes nothing; a key whose stored result differs (apart from wall time) is kept as it
 * was and counted as a conflict. */
#ifndef PD_SHARD_H
#define PD_SHARD_H
#include <stddef.h>
#include "cache.h"

/* The version of the material set substrate that this binary carries, or NULL when it has none. */
typedef const char *(*pd_material_version_fn)(void *ctx, const char *substrate);

typedef struct pd_merge_stats {
    long rows;      /* rows read from the shards */
    long added;     /* new keys written to the target */
    long kept;      /* keys already there with the same result */
    long conflicts; /* keys already there with a different result (kept as they were) */
} pd_merge_stats;

/* Check one shard file (it must exist; it is not created): every row of one of solver_versions (a NULL-terminated
 * list: this binary's, one per method), of a material set version mv gives. *rows gets its number of rows. */
pd_status pd_shard_verify(const char *path, const char *const *solver_versions, pd_material_version_fn mv, void *mv_ctx,
                          long *rows, pd_error *err);

/* Verify every shard, then merge them all into into in one transaction. */
pd_status pd_shard_merge(pd_cache *into, char *const *paths, int n, const char *const *solver_versions,
                         pd_material_version_fn mv, void *mv_ctx, pd_merge_stats *stats, pd_error *err);

/* Same result, apart from the wall time it took. */
int pd_shard_same_result(const pd_cache_result *a, const pd_cache_result *b);

#endif
