/* test_memo.c — the server's bounded memo (core/memo.h): a hit needs the same key and stamp, values
 * round-trip byte for byte, the slot count and the byte budget are never exceeded, and four threads
 * storing and reading at once only ever read back what was stored for that key. Also pd_cache_changed,
 * the check the map memo's generation rests on: another connection's commit and this connection's own
 * write are both seen, and nothing is reported when nothing changed. */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "cache.h"
#include "harness.h"
#include "memo.h"

PD_TEST(memo, hit_needs_same_key_and_stamp)
{
    pd_memo *m = NULL;
    pd_error err;
    PD_EXPECT(pd_memo_create(16, 1 << 16, &m, &err) == PD_OK, "create: %s", err.msg);
    pd_memo_put(m, "map|json", 8, 7, "{\"eta\":1}", 9);
    void *v = NULL;
    size_t n = 0;
    PD_EXPECT(pd_memo_get(m, "map|json", 8, 7, &v, &n) == 1, "same key and stamp hits");
    PD_EXPECT(n == 9 && memcmp(v, "{\"eta\":1}", 9) == 0, "value round-trips (%zu bytes)", n);
    free(v);
    PD_EXPECT(pd_memo_get(m, "map|json", 8, 8, &v, &n) == 0 && !v, "another stamp misses");
    PD_EXPECT(pd_memo_get(m, "map|csv", 7, 7, &v, &n) == 0, "another key misses");
    PD_EXPECT(pd_memo_get(m, "map|jso", 7, 7, &v, &n) == 0, "a prefix of the key misses");
    pd_memo_put(m, "map|json", 8, 8, "{}", 2); /* the same key at a new stamp replaces the entry */
    PD_EXPECT(pd_memo_get(m, "map|json", 8, 8, &v, &n) == 1 && n == 2, "replaced value");
    free(v);
    PD_EXPECT(pd_memo_get(m, "map|json", 8, 7, &v, &n) == 0, "the old stamp is gone");
    double x = 3.5, y = 0;
    pd_memo_put(m, "d", 1, 0, &x, sizeof x);
    PD_EXPECT(pd_memo_get_into(m, "d", 1, 0, &y, sizeof y) == 1 && y == 3.5, "get_into copies (%g)", y);
    PD_EXPECT(pd_memo_get_into(m, "d", 1, 0, &y, 4) == 0, "get_into refuses another size");
    pd_memo_stats s;
    pd_memo_get_stats(m, &s);
    PD_EXPECT_INT(s.entries, 2, "entries");
    PD_EXPECT_INT(s.bytes, 8 + 2 + 1 + sizeof x, "bytes = keys + values");
    pd_memo_free(m);
}

PD_TEST(memo, slots_and_byte_budget_bound_it)
{
    pd_memo *m = NULL;
    pd_error err;
    PD_EXPECT(pd_memo_create(32, 4000, &m, &err) == PD_OK, "create: %s", err.msg);
    char val[100];
    memset(val, 'x', sizeof val);
    for (int i = 0; i < 1000; i++) {
        char key[32];
        int kl = snprintf(key, sizeof key, "key-%d", i);
        pd_memo_put(m, key, (size_t)kl, 1, val, sizeof val);
        pd_memo_stats s;
        pd_memo_get_stats(m, &s);
        PD_EXPECT(s.entries <= 32 && s.bytes <= 4000, "after %d stores: %zu entries, %zu bytes", i + 1, s.entries,
                  s.bytes);
        void *v = NULL;
        size_t n = 0;
        PD_EXPECT(pd_memo_get(m, key, (size_t)kl, 1, &v, &n) == 1, "the newest store (%s) is there", key);
        free(v);
    }
    char big[5000] = {0};
    pd_memo_put(m, "big", 3, 1, big, sizeof big); /* over the whole budget: not stored */
    void *v = NULL;
    size_t n = 0;
    PD_EXPECT(pd_memo_get(m, "big", 3, 1, &v, &n) == 0, "a value over the budget is not kept");
    pd_memo_stats s;
    pd_memo_get_stats(m, &s);
    PD_EXPECT(s.evictions > 900, "old entries were evicted (%llu)", (unsigned long long)s.evictions);
    pd_memo_free(m);
}

typedef struct hammer {
    pd_memo *m;
    int id, bad;
} hammer;

/* Each value is its key repeated: a reader can tell a torn or foreign value. */
static void *hammer_main(void *arg)
{
    hammer *h = arg;
    for (int i = 0; i < 20000; i++) {
        char key[32], val[256];
        int kl = snprintf(key, sizeof key, "k%d", (i * 7 + h->id) % 300);
        size_t vl = (size_t)(kl * (1 + i % 8));
        for (size_t j = 0; j < vl; j++)
            val[j] = key[j % (size_t)kl];
        if (i % 3 == 0) pd_memo_put(h->m, key, (size_t)kl, 5, val, vl);
        void *got = NULL;
        size_t n = 0;
        if (pd_memo_get(h->m, key, (size_t)kl, 5, &got, &n)) {
            const char *g = got;
            for (size_t j = 0; j < n; j++)
                h->bad |= g[j] != key[j % (size_t)kl];
            h->bad |= n % (size_t)kl != 0;
            free(got);
        }
    }
    return NULL;
}

PD_TEST(memo, threads_read_only_what_was_stored)
{
    pd_memo *m = NULL;
    pd_error err;
    PD_EXPECT(pd_memo_create(64, 8000, &m, &err) == PD_OK, "create: %s", err.msg);
    pthread_t th[4];
    hammer h[4];
    for (int i = 0; i < 4; i++) {
        h[i] = (hammer){m, i, 0};
        PD_EXPECT(pthread_create(&th[i], NULL, hammer_main, &h[i]) == 0, "thread %d", i);
    }
    for (int i = 0; i < 4; i++)
        pthread_join(th[i], NULL);
    for (int i = 0; i < 4; i++)
        PD_EXPECT(!h[i].bad, "thread %d read a value that was not its key's", i);
    pd_memo_stats s;
    pd_memo_get_stats(m, &s);
    PD_EXPECT(s.hits > 0 && s.entries <= 64 && s.bytes <= 8000, "hits %llu, %zu entries, %zu bytes",
              (unsigned long long)s.hits, s.entries, s.bytes);
    pd_memo_free(m);
}

PD_TEST(memo, cache_changed_sees_other_and_own_writes)
{
    char path[] = "/tmp/pd-memo-XXXXXX";
    int fd = mkstemp(path);
    PD_EXPECT(fd >= 0, "temp file");
    close(fd);
    unlink(path);
    pd_cache *a = NULL, *b = NULL;
    pd_error err;
    PD_EXPECT(pd_cache_open(path, &a, &err) == PD_OK && pd_cache_open(path, &b, &err) == PD_OK, "open: %s", err.msg);
    int ch = 0;
    PD_EXPECT(pd_cache_changed(a, &ch, &err) == PD_OK && ch == 1, "the first call reports a change");
    PD_EXPECT(pd_cache_changed(a, &ch, &err) == PD_OK && ch == 0, "nothing written: no change");
    pd_cache_key k;
    PD_EXPECT(pd_cache_key_make("pa6", "1", "s", "coarse", 8960, 30e-6, 300, &k, &err) == PD_OK, "%s", err.msg);
    pd_cache_result r = {0};
    r.eta = 0.5;
    snprintf(r.end_reason, sizeof r.end_reason, "separated");
    PD_EXPECT(pd_cache_put(b, &k, &r, &err) == PD_OK, "put: %s", err.msg);
    PD_EXPECT(pd_cache_changed(a, &ch, &err) == PD_OK && ch == 1, "another connection's commit is seen");
    PD_EXPECT(pd_cache_changed(a, &ch, &err) == PD_OK && ch == 0, "seen once");
    PD_EXPECT(pd_cache_changed(b, &ch, &err) == PD_OK && ch == 1, "first call on b");
    r.eta = 0.25;
    PD_EXPECT(pd_cache_put(b, &k, &r, &err) == PD_OK, "put: %s", err.msg);
    PD_EXPECT(pd_cache_changed(b, &ch, &err) == PD_OK && ch == 1, "the connection's own write is seen");
    PD_EXPECT(pd_cache_changed(a, &ch, &err) == PD_OK && ch == 1, "and by the other connection");
    pd_cache_close(a);
    pd_cache_close(b);
    char side[600];
    unlink(path);
    snprintf(side, sizeof side, "%s-wal", path);
    unlink(side);
    snprintf(side, sizeof side, "%s-shm", path);
    unlink(side);
}
