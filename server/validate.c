/* validate.c — strict validation of request bodies (validate.h). Each check names the member it failed on
 * and says what was expected and what came. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "logfmt.h"
#include "particles.h"
#include "polydep/impact.h"
#include "validate.h"

static pd_status fail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static pd_status vfail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt,
                       va_list ap) __attribute__((format(printf, 5, 0)));

static pd_status vfail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt,
                       va_list ap)
{
    p->status = status;
    snprintf(p->field, sizeof p->field, "%s%s", prefix ? prefix : "", field ? field : "");
    /* "queries[3]." with no member: drop the trailing dot */
    size_t n = strlen(p->field);
    if (n && p->field[n - 1] == '.') p->field[n - 1] = '\0';
    vsnprintf(p->detail, sizeof p->detail, fmt, ap);
    return PD_EINVAL;
}

static pd_status fail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(p, status, prefix, field, fmt, ap);
    va_end(ap);
    return PD_EINVAL;
}

pd_status pd_validate_fail(pd_problem *p, unsigned status, const char *prefix, const char *field, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(p, status, prefix, field, fmt, ap);
    va_end(ap);
    return PD_EINVAL;
}

/* Length of the RFC 8259 section 6 number at s (at most n bytes): -? (0 | [1-9][0-9]*) (.[0-9]+)? ([eE][+-]?[0-9]+)?;
 * 0 when s does not start with one. */
static size_t json_number_len(const char *s, size_t n)
{
    size_t i = 0;
#define DIGIT(k) ((k) < n && s[k] >= '0' && s[k] <= '9')
    if (i < n && s[i] == '-') i++;
    if (i < n && s[i] == '0')
        i++;
    else if (DIGIT(i))
        while (DIGIT(i))
            i++;
    else
        return 0;
    if (i < n && s[i] == '.') {
        if (!DIGIT(i + 1)) return 0;
        for (i++; DIGIT(i); i++) {
        }
    }
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < n && (s[i] == '+' || s[i] == '-')) i++;
        if (!DIGIT(i)) return 0;
        while (DIGIT(i))
            i++;
    }
#undef DIGIT
    return i;
}

/* What cJSON accepts beyond RFC 8259 and we refuse: numbers with leading zeros or a bare dot ("030", "30.")
 * and the escape \u0000, which cJSON turns into a NUL that silently cuts the string ("pa6\u0000evil" would
 * be "pa6"). PD_OK when s is clean, else PD_EINVAL with *at the offset and *what the reason. */
static pd_status strict_scan(const char *s, size_t n, size_t *at, const char **what)
{
    int in_string = 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (in_string) {
            if (c == '"')
                in_string = 0;
            else if (c == '\\') {
                if (i + 5 < n && s[i + 1] == 'u' && memcmp(s + i + 2, "0000", 4) == 0) {
                    *at = i;
                    *what = "the escape \\u0000 (a NUL character) is not accepted in strings";
                    return PD_EINVAL;
                }
                i++; /* the escaped character, whatever it is */
            }
            continue;
        }
        if (c == '"') {
            in_string = 1;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            size_t end = i;
            while (end < n && strchr("0123456789+-.eE", s[end]) && s[end])
                end++;
            if (json_number_len(s + i, n - i) != end - i) {
                *at = i;
                *what = "a number that is not in JSON's form (no leading zeros, digits after the point)";
                return PD_EINVAL;
            }
            i = end - 1;
        }
    }
    return PD_OK;
}

cJSON *pd_validate_parse(const char *body, size_t len, pd_problem *p)
{
    if (!body || len == 0) {
        fail(p, 400, NULL, "body", "the request body is empty; expected a JSON object");
        return NULL;
    }
    if (memchr(body, '\0', len)) {
        fail(p, 400, NULL, "body", "the request body contains a NUL byte; expected JSON text");
        return NULL;
    }
    size_t bad_at = 0;
    const char *what = NULL;
    if (!pd_utf8_valid(body, len, &bad_at)) {
        fail(p, 400, NULL, "body", "the request body is not UTF-8 (RFC 8259 8.1): bad byte at offset %zu", bad_at);
        return NULL;
    }
    if (strict_scan(body, len, &bad_at, &what)) {
        fail(p, 400, NULL, "body", "%s (at byte %zu)", what, bad_at);
        return NULL;
    }
    const char *end = NULL;
    /* length + 1 so the terminating NUL lies inside the buffer (cJSON_ParseWithLengthOpts reads up to the NUL). */
    errno = 0;
    cJSON *root = cJSON_ParseWithLengthOpts(body, len + 1, &end, 1);
    if (!root && errno == ENOMEM) { /* cJSON reports a failed allocation as a parse error: not the client's */
        fail(p, 500, NULL, "body", "out of memory while parsing the request body; retry later");
        return NULL;
    }
    if (!root) {
        size_t at = end && end >= body && end <= body + len ? (size_t)(end - body) : 0;
        fail(p, 400, NULL, "body", "the request body is not valid JSON (error near byte %zu)", at);
        return NULL;
    }
    return root;
}

/* Every member of obj must be one of the names in known (NULL-terminated) and appear once. */
static pd_status check_members(const cJSON *obj, const char *prefix, const char *const *known, pd_problem *p)
{
    for (const cJSON *m = obj->child; m; m = m->next) {
        int ok = 0;
        for (int i = 0; known[i]; i++)
            if (m->string && strcmp(m->string, known[i]) == 0) ok = 1;
        if (!ok) {
            char allowed[200] = "";
            for (int i = 0; known[i]; i++) {
                size_t n = strlen(allowed);
                snprintf(allowed + n, sizeof allowed - n, "%s%s", i ? ", " : "", known[i]);
            }
            return fail(p, 422, prefix, m->string ? m->string : "?", "unknown member; allowed: %s", allowed);
        }
        for (const cJSON *o = obj->child; o != m; o = o->next)
            if (strcmp(o->string, m->string) == 0) return fail(p, 422, prefix, m->string, "member given twice");
    }
    return PD_OK;
}

static const char *type_name(const cJSON *v)
{
    if (cJSON_IsNumber(v)) return "a number";
    if (cJSON_IsString(v)) return "a string";
    if (cJSON_IsBool(v)) return "a boolean";
    if (cJSON_IsNull(v)) return "null";
    if (cJSON_IsArray(v)) return "an array";
    if (cJSON_IsObject(v)) return "an object";
    return "something else";
}

static pd_status number_in(const cJSON *v, const char *prefix, const char *field, double lo, double hi, int lo_open,
                           double *out, pd_problem *p)
{
    if (!cJSON_IsNumber(v)) return fail(p, 422, prefix, field, "expected a number, got %s", type_name(v));
    double x = v->valuedouble;
    if (!isfinite(x)) return fail(p, 422, prefix, field, "expected a finite number");
    if ((lo_open ? x <= lo : x < lo) || x > hi)
        return fail(p, 422, prefix, field, "must be in %s%g, %g], got %g", lo_open ? "(" : "[", lo, hi, x);
    *out = x;
    return PD_OK;
}

static pd_status string_id(const cJSON *v, const char *prefix, const char *field, char *dst, size_t n, pd_problem *p)
{
    if (!cJSON_IsString(v)) return fail(p, 422, prefix, field, "expected a string, got %s", type_name(v));
    size_t len = strlen(v->valuestring);
    if (len == 0 || len >= n) return fail(p, 422, prefix, field, "expected 1 to %zu characters", n - 1);
    for (size_t i = 0; i < len; i++) {
        char c = v->valuestring[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-'))
            return fail(p, 422, prefix, field, "expected letters, digits, '_' or '-'");
    }
    memcpy(dst, v->valuestring, len + 1);
    return PD_OK;
}

static pd_status particle(const cJSON *v, const char *prefix, pd_query *q, pd_problem *p)
{
    static const char *const known[] = {"material", "density_g_cm3", NULL};
    char pre[96];
    snprintf(pre, sizeof pre, "%sparticle.", prefix);
    if (!cJSON_IsObject(v)) return fail(p, 422, prefix, "particle", "expected an object, got %s", type_name(v));
    if (check_members(v, pre, known, p)) return PD_EINVAL;
    const cJSON *mat = cJSON_GetObjectItemCaseSensitive(v, "material");
    const cJSON *rho = cJSON_GetObjectItemCaseSensitive(v, "density_g_cm3");
    if (mat && rho) return fail(p, 422, prefix, "particle", "give either material or density_g_cm3, not both");
    if (!mat && !rho) return fail(p, 422, prefix, "particle", "give material (\"Cu\") or density_g_cm3");
    if (rho) {
        q->particle[0] = '\0';
        return number_in(rho, pre, "density_g_cm3", PD_DENSITY_MIN_G_CM3, PD_DENSITY_MAX_G_CM3, 0, &q->density_g_cm3,
                         p);
    }
    if (string_id(mat, pre, "material", q->particle, sizeof q->particle, p)) return PD_EINVAL;
    const pd_particle *pp = pd_particle_find(q->particle);
    if (!pp) {
        size_t n;
        const pd_particle *all = pd_particle_all(&n);
        char list[128] = "";
        for (size_t i = 0; i < n; i++) {
            size_t l = strlen(list);
            snprintf(list + l, sizeof list - l, "%s%s", i ? ", " : "", all[i].id);
        }
        return fail(p, 422, pre, "material", "unknown particle material '%s'; known: %s", q->particle, list);
    }
    q->density_g_cm3 = pp->density_g_cm3;
    return PD_OK;
}

pd_status pd_validate_members(const cJSON *obj, const char *prefix, const char *const *known, pd_problem *p)
{
    return check_members(obj, prefix, known, p);
}

pd_status pd_validate_number(const cJSON *v, const char *prefix, const char *field, double lo, double hi, int lo_open,
                             double *out, pd_problem *p)
{
    return number_in(v, prefix, field, lo, hi, lo_open, out, p);
}

pd_status pd_validate_id(const cJSON *v, const char *prefix, const char *field, char *dst, size_t n, pd_problem *p)
{
    return string_id(v, prefix, field, dst, n, p);
}

const char *pd_validate_type_name(const cJSON *v)
{
    return type_name(v);
}

pd_status pd_validate_method(const cJSON *v, const char *prefix, const char *field, int *method, pd_problem *p)
{
    pd_impact_method m;
    if (!cJSON_IsString(v)) return fail(p, 422, prefix, field, "expected a string, got %s", type_name(v));
    if (pd_impact_method_parse(v->valuestring, &m))
        return fail(p, 422, prefix, field,
                    "expected \"ale\" (the default: remapped mesh, no element deletion) or \"erosion\" (the seed "
                    "paper's element deletion)");
    *method = (int)m;
    return PD_OK;
}

pd_status pd_validate_method_arg(const char *text, int *method, pd_problem *p)
{
    pd_impact_method m;
    if (!text) return PD_OK;
    if (pd_impact_method_parse(text, &m))
        return fail(p, 422, NULL, "method", "expected ale or erosion, got '%.40s'", text);
    *method = (int)m;
    return PD_OK;
}

pd_status pd_validate_model(pd_query *q, int default_method, double substrate_failure_strain, const char *prefix,
                            pd_problem *p)
{
    if (q->method < 0) q->method = default_method;
    if (q->failure_strain < 0) return PD_OK;
    /* ALE deletes nothing: there it is where the regularised damage starts (core/solve.h, its own key) */
    if (q->method == PD_METHOD_ALE) return PD_OK;
    if (fabs(q->failure_strain - substrate_failure_strain) > 1e-9 * substrate_failure_strain)
        return fail(p, 422, prefix, "failure_strain",
                    "method erosion deletes at the substrate's failure strain, %g (part of its material set and cache "
                    "key), got %g; leave failure_strain out or give that value",
                    substrate_failure_strain, q->failure_strain);
    return PD_OK;
}

pd_status pd_validate_query(const cJSON *obj, const char *prefix, pd_query *q, pd_problem *p)
{
    static const char *const known[] = {
        "substrate",      "particle",         "diameter_um", "velocity_m_s", "mode",  "wait_s", "method",
        "failure_strain", "powder_mass_g_m2", "psd",         "process",      "spray", NULL};
    memset(q, 0, sizeof *q);
    q->wait_s = -1;
    q->method = -1;
    q->failure_strain = -1;
    if (!prefix) prefix = "";
    if (!cJSON_IsObject(obj)) return fail(p, 422, prefix, "", "expected a JSON object, got %s", type_name(obj));
    if (check_members(obj, prefix, known, p)) return PD_EINVAL;
    const cJSON *v;
    if (!(v = cJSON_GetObjectItemCaseSensitive(obj, "substrate")))
        return fail(p, 422, prefix, "substrate", "required (for example \"pa6\")");
    if (string_id(v, prefix, "substrate", q->substrate, sizeof q->substrate, p)) return PD_EINVAL;
    if (!(v = cJSON_GetObjectItemCaseSensitive(obj, "particle")))
        return fail(p, 422, prefix, "particle", "required: {\"material\":\"Cu\"} or {\"density_g_cm3\":8.96}");
    if (particle(v, prefix, q, p)) return PD_EINVAL;
    /* psd / process / spray: present here, their members checked by pd_powder_validate (powder.h) */
    q->has_psd = cJSON_GetObjectItemCaseSensitive(obj, "psd") != NULL;
    q->has_process = cJSON_GetObjectItemCaseSensitive(obj, "process") != NULL;
    q->has_spray = cJSON_GetObjectItemCaseSensitive(obj, "spray") != NULL;
    v = cJSON_GetObjectItemCaseSensitive(obj, "diameter_um");
    if (v && q->has_psd) return fail(p, 422, prefix, "psd", "give either diameter_um or psd, not both");
    if (!v && !q->has_psd)
        return fail(p, 422, prefix, "diameter_um",
                    "required: the particle diameter in micrometres (or a powder: psd {d10_um, d50_um, d90_um})");
    if (v && number_in(v, prefix, "diameter_um", PD_DIAMETER_MIN_UM, PD_DIAMETER_MAX_UM, 0, &q->diameter_um, p))
        return PD_EINVAL;
    v = cJSON_GetObjectItemCaseSensitive(obj, "velocity_m_s");
    if (v && q->has_process) return fail(p, 422, prefix, "process", "give either velocity_m_s or process, not both");
    if (!v && !q->has_process)
        return fail(p, 422, prefix, "velocity_m_s",
                    "required: the impact velocity in m/s (or the spray settings: process {gas, pressure_mpa, ...})");
    if (v && number_in(v, prefix, "velocity_m_s", PD_VELOCITY_MIN_M_S, PD_VELOCITY_MAX_M_S, 0, &q->velocity_m_s, p))
        return PD_EINVAL;
    if (q->has_spray && cJSON_GetObjectItemCaseSensitive(obj, "powder_mass_g_m2"))
        return fail(p, 422, prefix, "spray", "give either spray or powder_mass_g_m2 (the dose), not both");
    if ((v = cJSON_GetObjectItemCaseSensitive(obj, "mode"))) {
        if (!cJSON_IsString(v)) return fail(p, 422, prefix, "mode", "expected a string, got %s", type_name(v));
        if (strcmp(v->valuestring, "auto") == 0)
            q->mode = PD_MODE_AUTO;
        else if (strcmp(v->valuestring, "cached") == 0)
            q->mode = PD_MODE_CACHED;
        else if (strcmp(v->valuestring, "exact") == 0)
            q->mode = PD_MODE_EXACT;
        else
            return fail(p, 422, prefix, "mode", "expected \"auto\", \"cached\" or \"exact\"");
    }
    if ((v = cJSON_GetObjectItemCaseSensitive(obj, "wait_s")) &&
        number_in(v, prefix, "wait_s", 0, PD_WAIT_MAX_S, 0, &q->wait_s, p))
        return PD_EINVAL;
    if ((v = cJSON_GetObjectItemCaseSensitive(obj, "method")) && pd_validate_method(v, prefix, "method", &q->method, p))
        return PD_EINVAL;
    if ((v = cJSON_GetObjectItemCaseSensitive(obj, "failure_strain")) &&
        number_in(v, prefix, "failure_strain", 0, PD_FAILURE_STRAIN_MAX, 1, &q->failure_strain, p))
        return PD_EINVAL;
    if ((v = cJSON_GetObjectItemCaseSensitive(obj, "powder_mass_g_m2")) &&
        number_in(v, prefix, "powder_mass_g_m2", 0, PD_POWDER_MASS_MAX_G_M2, 1, &q->powder_mass_g_m2, p))
        return PD_EINVAL;
    return PD_OK;
}

const cJSON *pd_validate_batch(const cJSON *root, size_t *n, pd_problem *p)
{
    static const char *const known[] = {"queries", NULL};
    if (!cJSON_IsObject(root)) {
        fail(p, 422, NULL, "body", "expected a JSON object {\"queries\": [...]}, got %s", type_name(root));
        return NULL;
    }
    if (check_members(root, "", known, p)) return NULL;
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(root, "queries");
    if (!a) {
        fail(p, 422, NULL, "queries", "required: an array of prediction queries");
        return NULL;
    }
    if (!cJSON_IsArray(a)) {
        fail(p, 422, NULL, "queries", "expected an array, got %s", type_name(a));
        return NULL;
    }
    *n = (size_t)cJSON_GetArraySize(a);
    if (*n == 0 || *n > PD_BATCH_MAX) {
        fail(p, 422, NULL, "queries", "expected 1 to %d queries, got %zu", PD_BATCH_MAX, *n);
        return NULL;
    }
    return a;
}

static pd_status axis(const cJSON *root, const char *field, double lo, double hi, double *out, size_t *n, pd_problem *p)
{
    const cJSON *a = cJSON_GetObjectItemCaseSensitive(root, field);
    if (!a) return fail(p, 422, NULL, field, "required: an array of values");
    if (!cJSON_IsArray(a)) return fail(p, 422, NULL, field, "expected an array, got %s", type_name(a));
    int count = cJSON_GetArraySize(a);
    if (count < 1 || count > PD_MAP_AXIS_MAX)
        return fail(p, 422, NULL, field, "expected 1 to %d values, got %d", PD_MAP_AXIS_MAX, count);
    *n = 0;
    for (const cJSON *v = a->child; v; v = v->next) {
        char name[64];
        snprintf(name, sizeof name, "%s[%zu]", field, *n);
        if (number_in(v, NULL, name, lo, hi, 0, &out[*n], p)) return PD_EINVAL;
        for (size_t i = 0; i < *n; i++)
            if (out[i] == out[*n]) return fail(p, 422, NULL, name, "value %g given twice", out[*n]);
        (*n)++;
    }
    return PD_OK;
}

pd_status pd_validate_map_request(const cJSON *root, pd_map_request *m, pd_problem *p)
{
    static const char *const known[] = {"substrate",       "velocities_m_s", "process", "psd",
                                        "densities_g_cm3", "diameters_um",   "method",  NULL};
    memset(m, 0, sizeof *m);
    m->method = -1;
    if (!cJSON_IsObject(root)) return fail(p, 422, NULL, "body", "expected a JSON object, got %s", type_name(root));
    if (check_members(root, "", known, p)) return PD_EINVAL;
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(root, "substrate");
    if (!v) return fail(p, 422, NULL, "substrate", "required (for example \"pa6\")");
    if (string_id(v, "", "substrate", m->substrate, sizeof m->substrate, p)) return PD_EINVAL;
    if (cJSON_GetObjectItemCaseSensitive(root, "psd"))
        return fail(p, 422, NULL, "psd",
                    "a map is over single particle sizes (its diameter axis): a size distribution has no place in "
                    "it; ask POST /v1/predict with psd for one powder");
    if ((v = cJSON_GetObjectItemCaseSensitive(root, "method")) && pd_validate_method(v, "", "method", &m->method, p))
        return PD_EINVAL;
    m->has_process = cJSON_GetObjectItemCaseSensitive(root, "process") != NULL;
    if (m->has_process && cJSON_GetObjectItemCaseSensitive(root, "velocities_m_s"))
        return fail(
            p, 422, NULL, "process",
            "give either velocities_m_s or process (spray settings that give each cell its velocity), not both");
    if (m->has_process) m->n_velocity = 1; /* one velocity per cell, from the nozzle model (maps.c) */
    if ((!m->has_process &&
         axis(root, "velocities_m_s", PD_VELOCITY_MIN_M_S, PD_VELOCITY_MAX_M_S, m->velocity_m_s, &m->n_velocity, p)) ||
        axis(root, "densities_g_cm3", PD_DENSITY_MIN_G_CM3, PD_DENSITY_MAX_G_CM3, m->density_g_cm3, &m->n_density, p) ||
        axis(root, "diameters_um", PD_DIAMETER_MIN_UM, PD_DIAMETER_MAX_UM, m->diameter_um, &m->n_diameter, p))
        return PD_EINVAL;
    size_t total = m->n_velocity * m->n_density * m->n_diameter;
    if (total > PD_MAP_POINTS_MAX)
        return fail(p, 422, NULL, "body", "the grid has %zu points; at most %d per map", total, PD_MAP_POINTS_MAX);
    return PD_OK;
}

pd_status pd_validate_number_arg(const char *name, const char *text, double lo, double hi, double *out, pd_problem *p)
{
    if (!text || !*text) return fail(p, 400, NULL, name, "required query parameter");
    for (const char *c = text; *c; c++)
        if (!((*c >= '0' && *c <= '9') || *c == '.' || *c == '-' || *c == '+' || *c == 'e' || *c == 'E'))
            return fail(p, 400, NULL, name, "expected a decimal number, got '%.40s'", text);
    char *end = NULL;
    errno = 0;
    double x = strtod(text, &end);
    if (*end || errno || !isfinite(x)) return fail(p, 400, NULL, name, "expected a decimal number, got '%.40s'", text);
    if (x < lo || x > hi) return fail(p, 422, NULL, name, "must be in [%g, %g], got %g", lo, hi, x);
    *out = x;
    return PD_OK;
}
