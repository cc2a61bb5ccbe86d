/* cmd_merge.c — `polydep merge SHARD.db... --into DB`: gather the shards written by `polydep map --shard`
 * into one cache database (docs/deploy.md section 4). The checks and the rules are shard.c's; this binary
 * supplies its solver model version and the versions of the material sets it carries. */
#include <getopt.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cache.h"
#include "commands.h"
#include "shard.h"
#include "solve.h"
#include "substrates.h"

static const char *material_version(void *ctx, const char *substrate)
{
    const pd_substrate *s = pd_substrates_find(ctx, substrate);
    return s ? s->version : NULL;
}

static void usage(FILE *out)
{
    fprintf(out,
            "usage: polydep merge SHARD.db... --into DB\n"
            "  Merge the shard files written by 'polydep map --shard i/N' into DB (created if missing).\n"
            "  Shards from another solver model version (this binary: %s or %s) or another version of a\n"
            "  material set are refused; keys already in DB are kept. All shards are merged, or none.\n",
            pd_solve_model_version(PD_METHOD_ALE), pd_solve_model_version(PD_METHOD_EROSION));
}

int pd_cmd_merge(int argc, char **argv)
{
    static const struct option opts[] = {
        {"into", required_argument, NULL, 'i'}, {"help", no_argument, NULL, 'h'}, {NULL, 0, NULL, 0}};
    const char *into = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
        switch (c) {
        case 'i':
            into = optarg;
            break;
        case 'h':
            usage(stdout);
            return 0;
        default:
            usage(stderr);
            return 2;
        }
    }
    if (!into || optind >= argc) {
        fprintf(stderr, "polydep merge: give one or more shard files and --into DB\n");
        usage(stderr);
        return 2;
    }
    char **shards = argv + optind;
    int n = argc - optind;
    char target[PATH_MAX], other[PATH_MAX];
    if (realpath(into, target))
        for (int i = 0; i < n; i++)
            if (realpath(shards[i], other) && strcmp(target, other) == 0) {
                fprintf(stderr, "polydep merge: '%s' is the target itself\n", shards[i]);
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
    return status;
}
