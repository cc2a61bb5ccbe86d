/* memo.h — a small bounded, thread-safe memo of byte strings for polydepd's hot read paths: rendered
 * map bodies (maps.c) and nozzle solutions (powder.c). It lives on pd_server (no globals).
 *
 * An entry is (key bytes, stamp) -> value bytes. A lookup hits only when the key matches and the entry's
 * stamp equals the caller's: callers pass a generation that moves whenever the data the value was made
 * from may have changed, so an old entry is never returned (it is overwritten or evicted later).
 * The table has a fixed number of slots (open addressing, probing at most PD_MEMO_PROBE slots; a full
 * probe window evicts its least recently used entry) and a byte budget for keys + values; a value that
 * does not fit is simply not stored. One mutex guards it; values are copied in and out under it. */
#ifndef PD_MEMO_H
#define PD_MEMO_H
#include <stddef.h>
#include <stdint.h>
#include "polydep/status.h"

#define PD_MEMO_PROBE 8

typedef struct pd_memo pd_memo;

/* slots: entries at most; max_bytes: keys + values held at most. */
pd_status pd_memo_create(size_t slots, size_t max_bytes, pd_memo **out, pd_error *err);
void pd_memo_free(pd_memo *m);

/* 1 and *val (malloc'd copy, free it) / *val_len set on a hit with the same stamp; 0 otherwise (also when
 * the copy cannot be allocated). */
int pd_memo_get(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, void **val, size_t *val_len);
/* Like pd_memo_get for values of one known size: copies into out (out_len bytes) on a hit. */
int pd_memo_get_into(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, void *out, size_t out_len);
/* Store (replacing the key's entry). Silently does nothing when out of memory or over the budget: a memo
 * miss is always safe. */
void pd_memo_put(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, const void *val, size_t val_len);

/* Counters for tests and metrics. */
typedef struct pd_memo_stats {
    uint64_t hits, misses, stores, evictions;
    size_t entries, bytes;
} pd_memo_stats;
void pd_memo_get_stats(pd_memo *m, pd_memo_stats *s);

#endif
