/* memo.c — the bounded memo of byte strings (memo.h).
 *
 * Method: slots[] of entries; a key's home is hash % n_slots and it may live in any of the PD_MEMO_PROBE
 * slots from there (wrapping). Lookups compare all of them (empty slots do not end the probe, so
 * freeing an entry needs no tombstone). A store reuses the key's slot, else an empty one in the window,
 * else evicts the window's least recently used. Over the byte budget, entries are freed round-robin
 * from a cursor until the new one fits. Each entry is one allocation: key bytes then value bytes. */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include "memo.h"

typedef struct entry {
    unsigned char *blob; /* key_len bytes of key, then val_len bytes of value; NULL = empty slot */
    size_t key_len, val_len;
    uint64_t hash, stamp, used;
} entry;

struct pd_memo {
    pthread_mutex_t mu;
    entry *slot;
    size_t n_slots, max_bytes, bytes, entries, cursor;
    uint64_t tick;
    pd_memo_stats st;
};

/* FNV-1a, 64 bit. */
static uint64_t hash_bytes(const void *p, size_t n)
{
    const unsigned char *b = p;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

pd_status pd_memo_create(size_t slots, size_t max_bytes, pd_memo **out, pd_error *err)
{
    *out = NULL;
    if (slots < PD_MEMO_PROBE) slots = PD_MEMO_PROBE;
    pd_memo *m = calloc(1, sizeof *m);
    if (m) m->slot = calloc(slots, sizeof *m->slot);
    if (!m || !m->slot) {
        free(m);
        return pd_fail(err, PD_ENOMEM, "out of memory creating a %zu-slot memo", slots);
    }
    if (pthread_mutex_init(&m->mu, NULL)) {
        free(m->slot);
        free(m);
        return pd_fail(err, PD_EIO, "cannot create the memo's mutex");
    }
    m->n_slots = slots;
    m->max_bytes = max_bytes;
    *out = m;
    return PD_OK;
}

static void drop(pd_memo *m, entry *e)
{
    if (!e->blob) return;
    m->bytes -= e->key_len + e->val_len;
    m->entries--;
    free(e->blob);
    memset(e, 0, sizeof *e);
}

void pd_memo_free(pd_memo *m)
{
    if (!m) return;
    for (size_t i = 0; i < m->n_slots; i++)
        drop(m, &m->slot[i]);
    pthread_mutex_destroy(&m->mu);
    free(m->slot);
    free(m);
}

/* The slot holding key, or NULL. Under the lock. */
static entry *find(pd_memo *m, const void *key, size_t key_len, uint64_t h)
{
    for (size_t i = 0; i < PD_MEMO_PROBE; i++) {
        entry *e = &m->slot[(h + i) % m->n_slots];
        if (e->blob && e->hash == h && e->key_len == key_len && memcmp(e->blob, key, key_len) == 0) return e;
    }
    return NULL;
}

/* The entry for (key, stamp) with its use recorded, or NULL (counted as a miss). Under the lock. */
static entry *hit(pd_memo *m, const void *key, size_t key_len, uint64_t stamp)
{
    entry *e = find(m, key, key_len, hash_bytes(key, key_len));
    if (!e || e->stamp != stamp) {
        m->st.misses++;
        return NULL;
    }
    e->used = ++m->tick;
    m->st.hits++;
    return e;
}

int pd_memo_get(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, void **val, size_t *val_len)
{
    int found = 0;
    *val = NULL;
    *val_len = 0;
    pthread_mutex_lock(&m->mu);
    entry *e = hit(m, key, key_len, stamp);
    if (e && (*val = malloc(e->val_len ? e->val_len : 1))) {
        memcpy(*val, e->blob + e->key_len, e->val_len);
        *val_len = e->val_len;
        found = 1;
    }
    pthread_mutex_unlock(&m->mu);
    return found;
}

int pd_memo_get_into(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, void *out, size_t out_len)
{
    int found = 0;
    pthread_mutex_lock(&m->mu);
    entry *e = hit(m, key, key_len, stamp);
    if (e && e->val_len == out_len) {
        memcpy(out, e->blob + e->key_len, out_len);
        found = 1;
    }
    pthread_mutex_unlock(&m->mu);
    return found;
}

void pd_memo_put(pd_memo *m, const void *key, size_t key_len, uint64_t stamp, const void *val, size_t val_len)
{
    size_t need = key_len + val_len;
    if (need > m->max_bytes) return;
    unsigned char *blob = malloc(need ? need : 1);
    if (!blob) return;
    memcpy(blob, key, key_len);
    memcpy(blob + key_len, val, val_len);
    uint64_t h = hash_bytes(key, key_len);
    pthread_mutex_lock(&m->mu);
    entry *e = find(m, key, key_len, h);
    if (!e) { /* an empty slot in the window, else its least recently used */
        for (size_t i = 0; i < PD_MEMO_PROBE; i++) {
            entry *s = &m->slot[(h + i) % m->n_slots];
            if (!s->blob) {
                e = s;
                break;
            }
            if (!e || s->used < e->used) e = s;
        }
        if (e->blob) m->st.evictions++;
    }
    drop(m, e);
    for (size_t n = 0; m->bytes + need > m->max_bytes && n < m->n_slots; n++) { /* over budget */
        entry *s = &m->slot[m->cursor];
        m->cursor = (m->cursor + 1) % m->n_slots;
        if (s->blob) m->st.evictions++;
        drop(m, s);
    }
    *e = (entry){blob, key_len, val_len, h, stamp, ++m->tick};
    m->bytes += need;
    m->entries++;
    m->st.stores++;
    pthread_mutex_unlock(&m->mu);
}

void pd_memo_get_stats(pd_memo *m, pd_memo_stats *s)
{
    pthread_mutex_lock(&m->mu);
    *s = m->st;
    s->entries = m->entries;
    s->bytes = m->bytes;
    pthread_mutex_unlock(&m->mu);
}
