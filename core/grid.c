/* grid.c — parse a map's grid SPEC, number its points and cut it into shards (grid.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "grid.h"

/* Parse one number in full; 0 on success. */
static int parse_num(const char *s, size_t n, double *out)
{
    char buf[64], *end = NULL;
    if (n == 0 || n >= sizeof buf) return -1;
    memcpy(buf, s, n);
    buf[n] = '\0';
    errno = 0;
    double v = strtod(buf, &end);
    if (*end || errno || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

/* Values of a numeric axis: "a,b,c" or "start:stop:step", each times scale (unit to SI), all > 0. */
static pd_status parse_numbers(const char *name, const char *s, size_t n, double scale, double **out, size_t *count,
                               pd_error *err)
{
    double *v = NULL;
    size_t k = 0;
    const char *colon = memchr(s, ':', n);
    if (colon) {
        const char *c2 = memchr(colon + 1, ':', (size_t)(s + n - colon - 1));
        double a, b, step;
        if (!c2 || parse_num(s, (size_t)(colon - s), &a) || parse_num(colon + 1, (size_t)(c2 - colon - 1), &b) ||
            parse_num(c2 + 1, (size_t)(s + n - c2 - 1), &step))
            return pd_fail(err, PD_EINVAL, "grid axis %s: a range is start:stop:step, got '%.*s'", name, (int)n, s);
        if (!(step > 0) || b < a)
            return pd_fail(err, PD_EINVAL, "grid axis %s: want step > 0 and stop >= start in '%.*s'", name, (int)n, s);
        double span = (b - a) / step;
        if (span + 1 > PD_GRID_AXIS_MAX)
            return pd_fail(err, PD_EINVAL, "grid axis %s: more than %d values", name, PD_GRID_AXIS_MAX);
        size_t m = (size_t)floor(span + 1e-9) + 1;
        v = malloc(m * sizeof *v);
        if (!v) return pd_fail(err, PD_ENOMEM, "grid: out of memory");
        for (k = 0; k < m; k++)
            v[k] = (a + (double)k * step) * scale; /* no accumulated rounding */
    } else {
        size_t cap = 1;
        for (size_t i = 0; i < n; i++)
            cap += s[i] == ',';
        if (cap > PD_GRID_AXIS_MAX)
            return pd_fail(err, PD_EINVAL, "grid axis %s: more than %d values", name, PD_GRID_AXIS_MAX);
        v = malloc(cap * sizeof *v);
        if (!v) return pd_fail(err, PD_ENOMEM, "grid: out of memory");
        for (const char *p = s; p <= s + n;) {
            const char *comma = memchr(p, ',', (size_t)(s + n - p));
            const char *e = comma ? comma : s + n;
            double x;
            if (parse_num(p, (size_t)(e - p), &x)) {
                free(v);
                return pd_fail(err, PD_EINVAL, "grid axis %s: '%.*s' is not a number", name, (int)(e - p), p);
            }
            v[k++] = x * scale;
            p = e + 1;
        }
    }
    for (size_t i = 0; i < k; i++)
        if (!(v[i] > 0)) {
            free(v);
            return pd_fail(err, PD_EINVAL, "grid axis %s: values must be positive", name);
        }
    *out = v;
    *count = k;
    return PD_OK;
}

static pd_status parse_ids(const char *s, size_t n, pd_grid *g, pd_error *err)
{
    size_t cap = 1;
    for (size_t i = 0; i < n; i++)
        cap += s[i] == ',';
    if (cap > PD_GRID_AXIS_MAX) return pd_fail(err, PD_EINVAL, "grid axis p: too many particles");
    g->particle_id = calloc(cap, sizeof *g->particle_id);
    g->density_kg_m3 = calloc(cap, sizeof *g->density_kg_m3);
    if (!g->particle_id || !g->density_kg_m3) return pd_fail(err, PD_ENOMEM, "grid: out of memory");
    for (const char *p = s; p <= s + n;) {
        const char *comma = memchr(p, ',', (size_t)(s + n - p));
        const char *e = comma ? comma : s + n;
        if (e == p || (size_t)(e - p) >= PD_GRID_ID_MAX)
            return pd_fail(err, PD_EINVAL, "grid axis p: particle ids are 1..%d characters, got '%.*s'",
                           PD_GRID_ID_MAX - 1, (int)(e - p), p);
        memcpy(g->particle_id[g->n_particle], p, (size_t)(e - p));
        g->n_particle++;
        p = e + 1;
    }
    return PD_OK;
}

pd_status pd_grid_parse(const char *spec, pd_grid *g, pd_error *err)
{
    pd_status rc = PD_OK;
    memset(g, 0, sizeof *g);
    for (const char *p = spec; *p && !rc;) {
        const char *semi = strchr(p, ';');
        size_t len = semi ? (size_t)(semi - p) : strlen(p);
        const char *eq = memchr(p, '=', len);
        if (!eq) {
            rc = pd_fail(err, PD_EINVAL, "grid: '%.*s' is not AXIS=VALUES (axes v, d, p or rho)", (int)len, p);
            break;
        }
        size_t klen = (size_t)(eq - p), vlen = len - klen - 1;
        const char *val = eq + 1;
#define IS(name) (klen == strlen(name) && strncmp(p, name, klen) == 0)
        if (IS("v") && !g->velocity_m_s)
            rc = parse_numbers("v", val, vlen, 1.0, &g->velocity_m_s, &g->n_velocity, err);
        else if (IS("d") && !g->diameter_m)
            rc = parse_numbers("d", val, vlen, 1e-6, &g->diameter_m, &g->n_diameter, err); /* um -> m */
        else if (IS("p") && !g->n_particle && !g->density_kg_m3)
            rc = parse_ids(val, vlen, g, err);
        else if (IS("rho") && !g->n_particle && !g->density_kg_m3) {
            rc = parse_numbers("rho", val, vlen, 1000.0, &g->density_kg_m3, &g->n_particle, err); /* g/cm3 */
            if (!rc) g->particle_id = calloc(g->n_particle, sizeof *g->particle_id);
            if (!rc && !g->particle_id) rc = pd_fail(err, PD_ENOMEM, "grid: out of memory");
        } else
            rc = pd_fail(err, PD_EINVAL, "grid: unknown or repeated axis '%.*s' (v, d, and one of p, rho)", (int)klen,
                         p);
#undef IS
        p = semi ? semi + 1 : p + len;
    }
    if (!rc && (!g->n_velocity || !g->n_diameter || !g->n_particle))
        rc = pd_fail(err, PD_EINVAL, "grid: needs the axes v= (m/s), d= (um) and p= (ids) or rho= (g/cm3)");
    if (!rc && (double)g->n_velocity * (double)g->n_diameter * (double)g->n_particle > (double)PD_GRID_POINTS_MAX)
        rc = pd_fail(err, PD_EINVAL, "grid: more than %ld points", PD_GRID_POINTS_MAX);
    if (rc) pd_grid_free(g);
    return rc;
}

pd_status pd_grid_resolve(pd_grid *g, double (*lookup)(const char *id), pd_error *err)
{
    for (size_t i = 0; i < g->n_particle; i++) {
        if (!g->particle_id[i][0]) continue;
        double rho = lookup(g->particle_id[i]);
        if (!(rho > 0)) return pd_fail(err, PD_ENOTFOUND, "grid: unknown particle '%s'", g->particle_id[i]);
        g->density_kg_m3[i] = rho;
    }
    return PD_OK;
}

void pd_grid_free(pd_grid *g)
{
    free(g->velocity_m_s);
    free(g->diameter_m);
    free(g->particle_id);
    free(g->density_kg_m3);
    memset(g, 0, sizeof *g);
}

long pd_grid_count(const pd_grid *g)
{
    return (long)(g->n_velocity * g->n_diameter * g->n_particle);
}

void pd_grid_point_at(const pd_grid *g, long k, pd_grid_point *out)
{
    size_t u = (size_t)k;
    size_t iv = u % g->n_velocity, id = (u / g->n_velocity) % g->n_diameter, ip = u / (g->n_velocity * g->n_diameter);
    out->index = k;
    out->velocity_m_s = g->velocity_m_s[iv];
    out->diameter_m = g->diameter_m[id];
    out->density_kg_m3 = g->density_kg_m3[ip];
    out->particle_id = g->particle_id[ip];
}

pd_status pd_grid_shard_parse(const char *s, long *index, long *count, pd_error *err)
{
    char *end = NULL;
    errno = 0;
    long i = strtol(s, &end, 10);
    if (end == s || *end != '/' || errno)
        return pd_fail(err, PD_EINVAL, "--shard wants i/N (e.g. 3/8), got '%.40s'", s);
    const char *ns = end + 1;
    long n = strtol(ns, &end, 10);
    if (end == ns || *end || errno || n < 1 || n > 100000 || i < 0 || i >= n)
        return pd_fail(err, PD_EINVAL, "--shard wants i/N with 0 <= i < N <= 100000, got '%.40s'", s);
    *index = i;
    *count = n;
    return PD_OK;
}

long pd_grid_shard_size(const pd_grid *g, long index, long count)
{
    long total = pd_grid_count(g);
    return total > index ? (total - index + count - 1) / count : 0;
}
