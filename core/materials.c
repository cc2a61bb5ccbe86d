/* materials.c — material parameter sets as JSON data (core/materials.h). The solver never sees JSON:
 * this file converts units once, at the edge, into pd_tnm_params (SI). */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "embedded.h"
#include "materials.h"

#define MAX_FILE_BYTES (1 << 20)

typedef enum { U_STRESS, U_NONE, U_RATE, U_TEMP } unit_kind;

typedef struct {
    const char *name;
    size_t off; /* offset of the double in pd_tnm_params */
    unit_kind kind;
    int required;
    double lo, hi; /* allowed range in SI, inclusive */
    int lo_strict; /* 1: value must be > lo */
} tnm_field;

#define OFF(f) offsetof(pd_tnm_params, f)
static const tnm_field tnm_fields[] = {
    {"mu_a", OFF(mu_a_pa), U_STRESS, 1, 0, 1e12, 0},
    {"lambda_lock", OFF(lambda_lock), U_NONE, 1, 1, 100, 1},
    {"kappa", OFF(kappa_pa), U_STRESS, 1, 0, 1e13, 1},
    {"tau_hat_a", OFF(tau_hat_a_pa), U_STRESS, 1, 0, 1e12, 1},
    {"a", OFF(a_pressure), U_NONE, 1, 0, 10, 0},
    {"m_a", OFF(m_a), U_NONE, 1, 0, 500, 1},
    {"mu_bi", OFF(mu_bi_pa), U_STRESS, 1, 0, 1e12, 0},
    {"mu_bf", OFF(mu_bf_pa), U_STRESS, 1, 0, 1e12, 0},
    {"beta", OFF(beta), U_NONE, 1, 0, 1e4, 0},
    {"tau_hat_b", OFF(tau_hat_b_pa), U_STRESS, 1, 0, 1e12, 1},
    {"m_b", OFF(m_b), U_NONE, 1, 0, 500, 1},
    {"mu_c", OFF(mu_c_pa), U_STRESS, 1, 0, 1e12, 0},
    {"q", OFF(q), U_NONE, 1, 0, 100, 0},
    {"gamma_dot0", OFF(gamma_dot0_per_s), U_RATE, 0, 0, 1e30, 1},
    {"temperature", OFF(temperature_k), U_TEMP, 0, 0, 5000, 1},
    {"theta0", OFF(theta0_k), U_TEMP, 0, 0, 5000, 1},
    {"theta_hat", OFF(theta_hat_k), U_TEMP, 0, -1e6, 1e6, 0},
    {"n", OFF(n_temp), U_NONE, 0, -1e3, 1e3, 0},
};
#define N_TNM_FIELDS (sizeof tnm_fields / sizeof tnm_fields[0])

static const char *unit_si(unit_kind k)
{
    switch (k) {
    case U_STRESS:
        return "Pa";
    case U_RATE:
        return "1/s";
    case U_TEMP:
        return "K";
    default:
        return "-";
    }
}

/* Factor to SI for a unit string of the given kind, 0 if not accepted. */
static double unit_factor(unit_kind k, const char *u)
{
    switch (k) {
    case U_STRESS:
        if (!strcmp(u, "Pa")) return 1.0;
        if (!strcmp(u, "kPa")) return 1e3;
        if (!strcmp(u, "MPa")) return 1e6;
        if (!strcmp(u, "GPa")) return 1e9;
        return 0;
    case U_RATE:
        return !strcmp(u, "1/s") ? 1.0 : 0;
    case U_TEMP:
        return !strcmp(u, "K") ? 1.0 : 0;
    default:
        return (!strcmp(u, "-") || !strcmp(u, "1")) ? 1.0 : 0;
    }
}

static pd_status get_number(const cJSON *o, const char *field, const char *where, double lo, double hi, int lo_strict,
                            double *out, pd_error *err)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, field);
    if (!v) return pd_fail(err, PD_EINVAL, "material: missing field %s%s", where, field);
    if (!cJSON_IsNumber(v)) return pd_fail(err, PD_EINVAL, "material: %s%s must be a number", where, field);
    double x = v->valuedouble;
    if (!isfinite(x)) return pd_fail(err, PD_EINVAL, "material: %s%s must be finite", where, field);
    if ((lo_strict ? !(x > lo) : !(x >= lo)) || !(x <= hi))
        return pd_fail(err, PD_EINVAL, "material: %s%s must be in %s%g..%g], got %g", where, field,
                       lo_strict ? "(" : "[", lo, hi, x);
    *out = x;
    return PD_OK;
}

static pd_status get_string(const cJSON *o, const char *field, char *out, size_t size, pd_error *err)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, field);
    if (!v) return pd_fail(err, PD_EINVAL, "material: missing field %s", field);
    if (!cJSON_IsString(v)) return pd_fail(err, PD_EINVAL, "material: %s must be a string", field);
    size_t n = strlen(v->valuestring);
    if (n == 0 || n >= size)
        return pd_fail(err, PD_EINVAL, "material: %s must have 1..%zu characters", field, size - 1);
    memcpy(out, v->valuestring, n + 1);
    return PD_OK;
}

static int valid_id(const char *s)
{
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= '0' && *s <= '9') || *s == '_' || *s == '-')) return 0;
    return 1;
}

static pd_status parse_tnm(const cJSON *t, pd_tnm_params *p, pd_error *err)
{
    if (!cJSON_IsObject(t)) return pd_fail(err, PD_EINVAL, "material: tnm must be an object");
    memset(p, 0, sizeof *p);
    p->gamma_dot0_per_s = 1.0;
    p->temperature_k = 296.0;
    p->theta0_k = 296.0;
    p->kappa_mode = PD_TNM_KAPPA_PER_NETWORK;
    for (const cJSON *c = t->child; c; c = c->next) {
        int known = !strcmp(c->string, "kappa_mode") || !strcmp(c->string, "temperature_factors");
        for (size_t i = 0; i < N_TNM_FIELDS && !known; i++)
            known = !strcmp(c->string, tnm_fields[i].name);
        if (!known) return pd_fail(err, PD_EINVAL, "material: unknown field tnm.%s", c->string);
    }
    for (size_t i = 0; i < N_TNM_FIELDS; i++) {
        const tnm_field *fd = &tnm_fields[i];
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(t, fd->name);
        if (!v) {
            if (fd->required) return pd_fail(err, PD_EINVAL, "material: missing field tnm.%s", fd->name);
            continue;
        }
        if (!cJSON_IsObject(v))
            return pd_fail(err, PD_EINVAL, "material: tnm.%s must be {\"value\": number, \"unit\": \"%s\"}", fd->name,
                           unit_si(fd->kind));
        for (const cJSON *c = v->child; c; c = c->next)
            if (strcmp(c->string, "value") && strcmp(c->string, "unit"))
                return pd_fail(err, PD_EINVAL, "material: unknown field tnm.%s.%s", fd->name, c->string);
        const cJSON *u = cJSON_GetObjectItemCaseSensitive(v, "unit");
        if (!cJSON_IsString(u))
            return pd_fail(err, PD_EINVAL, "material: tnm.%s.unit must be a string (\"%s\")", fd->name,
                           unit_si(fd->kind));
        double k = unit_factor(fd->kind, u->valuestring);
        if (k == 0)
            return pd_fail(err, PD_EINVAL, "material: tnm.%s.unit \"%s\" is not accepted (use \"%s\"%s)", fd->name,
                           u->valuestring, unit_si(fd->kind), fd->kind == U_STRESS ? ", kPa, MPa or GPa" : "");
        char where[48];
        snprintf(where, sizeof where, "tnm.%s.", fd->name);
        double x;
        pd_status rc = get_number(v, "value", where, fd->lo / k, fd->hi / k, fd->lo_strict, &x, err);
        if (rc) return rc;
        *(double *)((char *)p + fd->off) = x * k;
    }
    const cJSON *km = cJSON_GetObjectItemCaseSensitive(t, "kappa_mode");
    if (km) {
        if (!cJSON_IsString(km)) return pd_fail(err, PD_EINVAL, "material: tnm.kappa_mode must be a string");
        if (!strcmp(km->valuestring, "per_network"))
            p->kappa_mode = PD_TNM_KAPPA_PER_NETWORK;
        else if (!strcmp(km->valuestring, "paper"))
            p->kappa_mode = PD_TNM_KAPPA_PAPER;
        else if (!strcmp(km->valuestring, "total"))
            p->kappa_mode = PD_TNM_KAPPA_TOTAL;
        else
            return pd_fail(err, PD_EINVAL,
                           "material: tnm.kappa_mode must be \"per_network\", \"paper\" or \"total\", got \"%s\"",
                           km->valuestring);
    }
    const cJSON *tf = cJSON_GetObjectItemCaseSensitive(t, "temperature_factors");
    if (tf) {
        if (!cJSON_IsBool(tf))
            return pd_fail(err, PD_EINVAL, "material: tnm.temperature_factors must be true or false");
        p->temperature_factors = cJSON_IsTrue(tf);
    }
    pd_error e2;
    if (pd_tnm_params_check(p, &e2)) return pd_fail(err, PD_EINVAL, "material: %s", e2.msg);
    return PD_OK;
}

static const char *const top_fields[] = {
    "id", "name", "version", "model", "density_kg_m3", "failure_strain", "eta_threshold", "tnm", "provenance"};

pd_status pd_material_parse(const char *json, size_t len, pd_material_set *out, pd_error *err)
{
    memset(out, 0, sizeof *out);
    if (!json) return pd_fail(err, PD_EINVAL, "material: no text");
    cJSON *root = cJSON_ParseWithLength(json, len);
    if (!root) return pd_fail(err, PD_EINVAL, "material: not valid JSON");
    pd_status rc = PD_OK;
    if (!cJSON_IsObject(root)) {
        rc = pd_fail(err, PD_EINVAL, "material: the document must be a JSON object");
        goto done;
    }
    for (const cJSON *c = root->child; c; c = c->next) {
        int known = 0;
        for (size_t i = 0; i < sizeof top_fields / sizeof top_fields[0] && !known; i++)
            known = !strcmp(c->string, top_fields[i]);
        if (!known) {
            rc = pd_fail(err, PD_EINVAL, "material: unknown field %s", c->string);
            goto done;
        }
    }
    if ((rc = get_string(root, "id", out->id, sizeof out->id, err))) goto done;
    if (!valid_id(out->id)) {
        rc = pd_fail(err, PD_EINVAL, "material: id must use only a-z, 0-9, _ and -, got \"%s\"", out->id);
        goto done;
    }
    if ((rc = get_string(root, "name", out->name, sizeof out->name, err))) goto done;
    if ((rc = get_string(root, "version", out->version, sizeof out->version, err))) goto done;
    char model[16];
    if ((rc = get_string(root, "model", model, sizeof model, err))) goto done;
    if (strcmp(model, "tnm")) {
        rc = pd_fail(err, PD_EINVAL, "material: model must be \"tnm\", got \"%s\"", model);
        goto done;
    }
    if ((rc = get_number(root, "density_kg_m3", "", 100, 30000, 0, &out->density_kg_m3, err))) goto done;
    if ((rc = get_number(root, "failure_strain", "", 0, 100, 0, &out->failure_strain, err))) goto done;
    if ((rc = get_number(root, "eta_threshold", "", 0, 1, 1, &out->eta_threshold, err))) goto done;
    const cJSON *t = cJSON_GetObjectItemCaseSensitive(root, "tnm");
    if (!t) {
        rc = pd_fail(err, PD_EINVAL, "material: missing field tnm");
        goto done;
    }
    if ((rc = parse_tnm(t, &out->tnm, err))) goto done;
    const cJSON *pv = cJSON_GetObjectItemCaseSensitive(root, "provenance");
    if (!cJSON_IsObject(pv)) {
        rc = pd_fail(err, PD_EINVAL, "material: provenance must be an object (with a \"summary\" string)");
        goto done;
    }
    if (!cJSON_IsString(cJSON_GetObjectItemCaseSensitive(pv, "summary"))) {
        rc =
            pd_fail(err, PD_EINVAL, "material: provenance.summary must be a string saying where the numbers come from");
        goto done;
    }
    out->json = malloc(len + 1);
    if (!out->json) {
        rc = pd_fail(err, PD_ENOMEM, "material: out of memory");
        goto done;
    }
    memcpy(out->json, json, len);
    out->json[len] = '\0';
done:
    cJSON_Delete(root);
    if (rc) memset(out, 0, sizeof *out);
    return rc;
}

pd_status pd_material_load_embedded(const char *id, pd_material_set *out, pd_error *err)
{
    memset(out, 0, sizeof *out);
    if (!id || !*id || strlen(id) > 31 || !valid_id(id))
        return pd_fail(err, PD_ENOTFOUND, "no material set with id \"%s\"", id ? id : "");
    char path[64];
    snprintf(path, sizeof path, "schema/materials/%s.json", id);
    const pd_embedded_file *f = pd_embedded_find(path);
    if (!f) return pd_fail(err, PD_ENOTFOUND, "no material set with id \"%s\"", id);
    pd_status rc = pd_material_parse((const char *)f->data, f->size, out, err);
    if (rc) return rc;
    if (strcmp(out->id, id)) {
        pd_material_free(out);
        return pd_fail(err, PD_EINTERNAL, "embedded %s has id \"%s\"", path, out->id);
    }
    return PD_OK;
}

pd_status pd_material_load_file(const char *path, pd_material_set *out, pd_error *err)
{
    memset(out, 0, sizeof *out);
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        int e = errno;
        return pd_fail(err, e == ENOENT ? PD_ENOTFOUND : PD_EIO, "cannot open material file %s: %s", path, strerror(e));
    }
    char *buf = malloc(MAX_FILE_BYTES + 1);
    if (!buf) {
        fclose(fp);
        return pd_fail(err, PD_ENOMEM, "material: out of memory");
    }
    size_t n = fread(buf, 1, MAX_FILE_BYTES + 1, fp);
    int bad = ferror(fp);
    fclose(fp);
    pd_status rc;
    if (bad)
        rc = pd_fail(err, PD_EIO, "cannot read material file %s", path);
    else if (n > MAX_FILE_BYTES)
        rc = pd_fail(err, PD_EINVAL, "material file %s is larger than 1 MiB", path);
    else {
        rc = pd_material_parse(buf, n, out, err);
        if (rc && err) {
            char inner[PD_ERROR_MSG_MAX];
            memcpy(inner, err->msg, sizeof inner);
            pd_fail(err, rc, "%s: %s", path, inner);
        }
    }
    free(buf);
    return rc;
}

pd_status pd_material_load_any(const char *id_or_path, pd_material_set *out, pd_error *err)
{
    if (id_or_path && valid_id(id_or_path) && strlen(id_or_path) <= 31) {
        pd_status rc = pd_material_load_embedded(id_or_path, out, err);
        if (rc != PD_ENOTFOUND) return rc;
        FILE *fp = fopen(id_or_path, "rb");
        if (!fp) return rc;
        fclose(fp);
    }
    return pd_material_load_file(id_or_path, out, err);
}

void pd_material_free(pd_material_set *m)
{
    if (!m) return;
    free(m->json);
    m->json = NULL;
}

size_t pd_material_list_embedded(char ids[][32], size_t max)
{
    static const char pre[] = "schema/materials/";
    size_t n = 0;
    for (const pd_embedded_file *f = pd_embedded_files; f->path; f++) {
        size_t l = strlen(f->path);
        if (strncmp(f->path, pre, sizeof pre - 1) || l < sizeof pre + 5 || strcmp(f->path + l - 5, ".json")) continue;
        size_t il = l - (sizeof pre - 1) - 5;
        if (n < max && il < 32) {
            memcpy(ids[n], f->path + sizeof pre - 1, il);
            ids[n][il] = '\0';
        }
        n++;
    }
    return n;
}

static int add_param(cJSON *t, const char *name, double v, const char *unit)
{
    cJSON *o = cJSON_AddObjectToObject(t, name);
    return o && cJSON_AddNumberToObject(o, "value", v) && cJSON_AddStringToObject(o, "unit", unit) ? 0 : -1;
}

char *pd_material_format(const pd_material_set *m, const char *provenance_json, pd_error *err)
{
    cJSON *root = cJSON_CreateObject(), *prov = provenance_json ? cJSON_Parse(provenance_json) : NULL;
    char *text = NULL;
    if (!root) goto nomem;
    if (!cJSON_IsObject(prov)) {
        cJSON_Delete(root);
        cJSON_Delete(prov);
        pd_fail(err, PD_EINVAL, "material: provenance must be a JSON object");
        return NULL;
    }
    cJSON_AddStringToObject(root, "id", m->id);
    cJSON_AddStringToObject(root, "name", m->name);
    cJSON_AddStringToObject(root, "version", m->version);
    cJSON_AddStringToObject(root, "model", "tnm");
    cJSON_AddNumberToObject(root, "density_kg_m3", m->density_kg_m3);
    cJSON_AddNumberToObject(root, "failure_strain", m->failure_strain);
    cJSON_AddNumberToObject(root, "eta_threshold", m->eta_threshold);
    cJSON *t = cJSON_AddObjectToObject(root, "tnm");
    if (!t) goto nomem;
    for (size_t i = 0; i < N_TNM_FIELDS; i++) {
        const tnm_field *fd = &tnm_fields[i];
        if (fd->kind == U_TEMP && !m->tnm.temperature_factors) continue;
        if (!strcmp(fd->name, "n") && !m->tnm.temperature_factors) continue;
        if (add_param(t, fd->name, *(const double *)((const char *)&m->tnm + fd->off), unit_si(fd->kind))) goto nomem;
    }
    static const char *const km[] = {"per_network", "paper", "total"};
    cJSON_AddStringToObject(t, "kappa_mode", km[m->tnm.kappa_mode]);
    cJSON_AddBoolToObject(t, "temperature_factors", m->tnm.temperature_factors != 0);
    cJSON_AddItemToObject(root, "provenance", prov);
    prov = NULL;
    text = cJSON_Print(root);
    cJSON_Delete(root);
    if (!text) goto nomem;
    /* cJSON_malloc is malloc by default; copy so the caller can free() portably, with a final newline */
    size_t n = strlen(text);
    char *out = malloc(n + 2);
    if (!out) {
        cJSON_free(text);
        goto nomem2;
    }
    memcpy(out, text, n);
    out[n] = '\n';
    out[n + 1] = '\0';
    cJSON_free(text);
    return out;
nomem:
    cJSON_Delete(root);
    cJSON_Delete(prov);
nomem2:
    pd_fail(err, PD_ENOMEM, "material: out of memory");
    return NULL;
}
