/* test_team.c — the worker team of the element loop (team.h): every index runs exactly once, on a slot in
 * range, for any team size and chunk. */
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#include "harness.h"
#include "polydep/team.h"

typedef struct {
    atomic_int *hits;
    int threads, bad_slot;
} count_job;

static void count_chunk(void *ctx, size_t b, size_t e, int slot)
{
    count_job *j = ctx;
    if (slot < 0 || slot >= j->threads) j->bad_slot = 1;
    for (size_t i = b; i < e; i++)
        atomic_fetch_add(&j->hits[i], 1);
}

PD_TEST(team, every_index_runs_once_for_any_size_and_chunk)
{
    enum { N = 1003 };
    atomic_int *hits = malloc(N * sizeof *hits);
    PD_EXPECT(hits != NULL, "memory");
    static const int sizes[] = {1, 2, 3, 16};
    static const size_t chunks[] = {1, 7, 32, 2000};
    for (size_t a = 0; a < sizeof sizes / sizeof sizes[0]; a++) {
        pd_team *team = NULL;
        pd_error err;
        PD_EXPECT(pd_team_create(sizes[a], &team, &err) == PD_OK, "team of %d: %s", sizes[a], err.msg);
        PD_EXPECT_INT(pd_team_threads(team), sizes[a], "threads");
        for (size_t c = 0; c < sizeof chunks / sizeof chunks[0]; c++)
            for (int round = 0; round < 50; round++) { /* many runs: a lost wake-up would hang or miss chunks */
                for (int i = 0; i < N; i++)
                    atomic_init(&hits[i], 0);
                count_job j = {hits, sizes[a], 0};
                pd_team_run(team, N, chunks[c], count_chunk, &j);
                int wrong = -1;
                for (int i = 0; i < N && wrong < 0; i++)
                    if (atomic_load(&hits[i]) != 1) wrong = i;
                PD_EXPECT(wrong < 0 && !j.bad_slot, "%d threads, chunk %zu: index %d ran %d times (slot ok: %d)",
                          sizes[a], chunks[c], wrong, wrong < 0 ? 1 : atomic_load(&hits[wrong]), !j.bad_slot);
            }
        pd_team_destroy(team);
    }
    free(hits);
    pd_team *team = NULL;
    pd_error err;
    PD_EXPECT(pd_team_create(0, &team, &err) == PD_EINVAL && team == NULL, "a team of 0 is refused");
    PD_EXPECT(pd_team_create(PD_TEAM_MAX + 1, &team, &err) == PD_EINVAL, "a team above PD_TEAM_MAX is refused");
}

typedef struct {
    int *out;
    int round;
} write_job;

static void write_chunk(void *ctx, size_t b, size_t e, int slot)
{
    (void)slot;
    write_job *j = ctx;
    for (size_t i = b; i < e; i++)
        j->out[i] = j->round * 4096 + (int)i; /* plain stores: the run's end must publish them to the caller */
}

/* Runs back to back (the workers catch them spinning) and runs after a pause longer than the spin (the workers
 * have gone to sleep and must be woken): every plain store of the workers is seen by the caller after the run. */
PD_TEST(team, runs_after_a_spin_or_a_sleep_publish_every_store)
{
    enum { N = 4000 };
    int *out = calloc(N, sizeof *out);
    PD_EXPECT(out != NULL, "memory");
    pd_team *team = NULL;
    pd_error err;
    PD_EXPECT(pd_team_create(2, &team, &err) == PD_OK, "team of 2: %s", err.msg);
    for (int round = 1; round <= 300; round++) {
        if (round % 30 == 0) {
            struct timespec ts = {0, 5000000}; /* 5 ms, beyond the 1 ms spin (SPIN_NS) */
            nanosleep(&ts, NULL);
        }
        write_job j = {out, round};
        pd_team_run(team, N, 16, write_chunk, &j);
        int wrong = -1;
        for (int i = 0; i < N && wrong < 0; i++)
            if (out[i] != round * 4096 + i) wrong = i;
        PD_EXPECT(wrong < 0, "round %d: index %d holds %d", round, wrong, wrong < 0 ? 0 : out[wrong]);
    }
    pd_team_destroy(team);
    free(out);
}
