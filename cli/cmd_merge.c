/* cmd_merge.c — `polydep merge SHARD.db... --into DB`: gather the shards written by `polydep map --shard`
 * into one cache database (docs/deploy.md section 4). The checks and the rules are shard.c's; this binary
 * supplies its solver model version and the versions of the material sets it carries. */
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cache.h"
#include "cli_args.h"
#include "commands.h"
#include "shard.h"
#include "solve.h"
#include "substrates.h"

static const char *material_version(void *ctx, const char *substrate)
{
    const pd_substrate *s = pd_substrates_find(ctx, substrate);
    return s ? s->version : NULL;
}

static const char synopsis[] = "usage: polydep merge SHARD.db... --into DB\n";

static void usage(FILE *out, const pd_cli_opt *opts)
{
    char footer[512];
    snprintf(footer, sizeof footer,
             "  Merge the shard files written by 'polydep map --shard i/N' into DB (created if missing).\n"
             "  Shards from another solver model version (this binary: %s or %s) or another\n"
             "  version of a material set are refused; keys already in DB are kept. All shards are merged, or none.\n",
             pd_solve_model_version(PD_METHOD_ALE), pd_solve_model_version(PD_METHOD_EROSION));
    pd_cli_usage(out, synopsis, opts, footer);
}

int pd_cmd_merge(int argc, char **argv)
{
    const char *into = NULL;
    char **shards = calloc((size_t)argc, sizeof *shards);
    int n = 0;
    if (!shards) {
        fprintf(stderr, "polydep merge: out of memory\n");
        return 1;
    }
    const pd_cli_opt opts[] = {
        {.name = "--into", .kind = PD_CLI_TEXT, .dst = &into, .unit = "DB", .help = "the cache database to merge into"},
        {.kind = PD_CLI_ARGS, .dst = shards, .max = argc, .count = &n},
        {0},
    };
    int rc = pd_cli_parse("merge", opts, argc, argv);
    if (rc < 0) usage(stdout, opts);
    if (!rc && (!into || n == 0)) {
        fprintf(stderr, "polydep merge: give one or more shard files and --into DB\n");
        usage(stderr, opts);
        rc = 2;
    }
    if (rc) {
        free(shards);
        return rc < 0 ? 0 : rc;
    }
    char target[PATH_MAX], other[PATH_MAX];
    if (realpath(into, target))
        for (int i = 0; i < n; i++)
            if (realpath(shards[i], other) && strcmp(target, other) == 0) {
                fprintf(stderr, "polydep merge: '%s' is the target itself\n", shards[i]);
                free(shards);
                return 2;
            }

    pd_error err = {{0}};
    pd_substrates subs = {0};
    pd_cache *db = NULL;
    pd_merge_stats st;
    int status = 1;
    if (pd_substrates_load(&subs, &err)) {
        fprintf(stderr, "polydep merge: %s\n", err.msg);
        goto done;
    }
    /* this binary's solver versions, one per method (solve.h) */
    const char *const ours[] = {pd_solve_model_version(PD_METHOD_ALE), pd_solve_model_version(PD_METHOD_EROSION), NULL};
    /* Refuse before the target is created or touched. */
    for (int i = 0; i < n; i++) {
        long rows = 0;
        if (pd_shard_verify(shards[i], ours, material_version, &subs, &rows, &err)) {
            fprintf(stderr, "polydep merge: %s (nothing merged)\n", err.msg);
            goto done;
        }
    }
    if (pd_cache_open(into, &db, &err)) {
        fprintf(stderr, "polydep merge: %s\n", err.msg);
        goto done;
    }
    if (pd_shard_merge(db, shards, n, ours, material_version, &subs, &st, &err)) {
        fprintf(stderr, "polydep merge: %s (nothing merged)\n", err.msg);
        goto done;
    }
    fprintf(stderr, "polydep merge: %d shard(s), %ld rows: %ld added, %ld already present, %ld conflicting -> %s\n", n,
            st.rows, st.added, st.kept, st.conflicts, into);
    status = st.conflicts ? 1 : 0;
done:
    pd_cache_close(db);
    pd_substrates_free(&subs);
    free(shards);
    return status;
}
