/* history_api.c — the stored history of a solved result (history_api.h). The stored JSON text is columns
 * (core/solve.c); JSON adds the key, CSV writes one table as rows. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cache.h"
#include "history_api.h"
#include "jsonutil.h"
#include "server.h"

#define PREFIX "/v1/results/"
#define SUFFIX "/history"

/* The energy columns in the CSV's order (the stored names, core/solve.c). */
static const char *const energy_cols[] = {
    "t_s",       "kinetic_particle_j", "kinetic_substrate_j", "strain_j", "plastic_j", "artificial_j",
    "viscous_j", "friction_j",         "contact_j",           "remap_j",  "damage_j",  "total_j",
    NULL};
static const char *const crater_cols[] = {"r_m", "z_m", NULL};

/* 1 when id is 16 lower-case hex digits (pd_cache_result_id). */
static int id_ok(const char *id, size_t n)
{
    if (n != PD_CACHE_RESULT_ID_LEN - 1) return 0;
    for (size_t i = 0; i < n; i++)
        if (!((id[i] >= '0' && id[i] <= '9') || (id[i] >= 'a' && id[i] <= 'f'))) return 0;
    return 1;
}

/* The table obj (columns cols) as CSV rows; NULL when out of memory. */
static char *table_csv(const cJSON *obj, const char *const *cols)
{
    size_t ncol = 0, nrow = 0, cap = 4096, len = 0;
    int seen = 0;
    const cJSON *arr[16];
    while (cols[ncol]) { /* a column a stored history lacks (older than the column) is written as 0 */
        arr[ncol] = cJSON_GetObjectItemCaseSensitive(obj, cols[ncol]);
        size_t n = (size_t)cJSON_GetArraySize(arr[ncol]);
        if (arr[ncol] && (!seen || n < nrow)) nrow = n, seen = 1;
        ncol++;
    }
    char *s = malloc(cap);
    if (!s) return NULL;
    const cJSON *cur[16];
    for (size_t c = 0; c < ncol; c++)
        cur[c] = arr[c] ? arr[c]->child : NULL;
    for (size_t r = 0; r <= nrow; r++) {
        for (size_t c = 0; c < ncol; c++) {
            if (cap - len < 64) {
                char *t = realloc(s, cap *= 2);
                if (!t) {
                    free(s);
                    return NULL;
                }
                s = t;
            }
            if (r == 0) {
                len += (size_t)snprintf(s + len, cap - len, "%s%s", c ? "," : "", cols[c]);
            } else {
                len += (size_t)snprintf(s + len, cap - len, "%s%.6g", c ? "," : "", cur[c] ? cur[c]->valuedouble : 0);
                cur[c] = cur[c] ? cur[c]->next : NULL;
            }
        }
        s[len++] = '\n';
        s[len] = '\0';
    }
    return s;
}

/* 1 when the client asked for CSV: ?format=csv, or no format and an Accept naming text/csv. */
static int wants_csv(pd_request *req, const char *format)
{
    if (format) return strcmp(format, "csv") == 0;
    const char *acc = MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_ACCEPT);
    return acc && strstr(acc, "text/csv") != NULL;
}

enum MHD_Result pd_history_get(pd_request *req)
{
    static const char *const allowed[] = {"format", "part", NULL};
    const char *bad = NULL;
    if (pd_http_args_check(req, allowed, &bad)) {
        char detail[160];
        snprintf(detail, sizeof detail, "unknown or repeated query parameter '%.60s'; allowed: format, part", bad);
        return pd_http_problem(req, 400, NULL, bad, detail);
    }
    const char *format = pd_http_arg(req, "format"), *part = pd_http_arg(req, "part");
    if (format && strcmp(format, "json") && strcmp(format, "csv"))
        return pd_http_problem(req, 400, NULL, "format", "expected json or csv");
    if (part && strcmp(part, "energy") && strcmp(part, "crater"))
        return pd_http_problem(req, 400, NULL, "part", "expected energy or crater (the table a CSV answer holds)");
    const char *id = req->url + strlen(PREFIX);
    size_t n = strlen(id) - strlen(SUFFIX);
    char detail[320];
    if (!id_ok(id, n)) {
        snprintf(detail, sizeof detail,
                 "'%.*s' is not a result id: expected the 16 hex digits of a predict answer's result_id",
                 (int)(n > 40 ? 40 : n), id);
        return pd_http_problem(req, 404, NULL, "id", detail);
    }
    char rid[PD_CACHE_RESULT_ID_LEN];
    memcpy(rid, id, n);
    rid[n] = '\0';
    pd_error err = {{0}};
    pd_cache *c = pd_server_cache(req->srv, &err);
    if (!c) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    pd_cache_key key;
    char *text = NULL;
    int found = 0;
    pd_status rc = pd_cache_history_get(c, rid, &key, &text, &found, &err);
    pd_server_cache_return(req->srv, c);
    if (rc) return pd_http_problem(req, 500, NULL, NULL, err.msg);
    if (!found) {
        snprintf(detail, sizeof detail,
                 "no stored history for result %s: no result has this id, or it was solved before histories were "
                 "stored (schema version 8); a new solve of that point (another material or solver version, or "
                 "`polydep map` into a fresh file) stores one",
                 rid);
        return pd_http_problem(req, 404, NULL, "id", detail);
    }
    cJSON *stored = cJSON_Parse(text);
    free(text);
    if (!stored) return pd_http_problem(req, 500, NULL, NULL, "the stored history is not JSON (or out of memory)");
    enum MHD_Result answer;
    if (wants_csv(req, format)) {
        int crater = part && strcmp(part, "crater") == 0;
        char *csv = table_csv(cJSON_GetObjectItemCaseSensitive(stored, crater ? "crater_profile" : "energy"),
                              crater ? crater_cols : energy_cols);
        answer = csv ? pd_http_send(req, 200, "text/csv; charset=utf-8", csv, strlen(csv))
                     : pd_http_problem(req, 500, NULL, NULL, "out of memory");
        free(csv);
        cJSON_Delete(stored);
        return answer;
    }
    char ks[PD_CACHE_KEY_MAX];
    pd_cache_key_str(&key, ks, sizeof ks);
    cJSON *j = cJSON_CreateObject();
    if (!j) {
        cJSON_Delete(stored);
        return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    }
    cJSON *in = cJSON_AddObjectToObject(j, "inputs");
    int moved = pd_json_move_members(j, stored) == 0; /* stored is gone either way */
    int fail = !moved || !in || !cJSON_AddStringToObject(j, "result_id", rid);
    if (!fail)
        fail = !cJSON_AddStringToObject(in, "substrate", key.substrate) ||
               !cJSON_AddNumberToObject(in, "density_g_cm3", 1e-3 * pd_cache_key_density_kg_m3(&key)) ||
               !cJSON_AddNumberToObject(in, "diameter_um", 1e6 * pd_cache_key_diameter_m(&key)) ||
               !cJSON_AddNumberToObject(in, "velocity_m_s", (double)key.velocity_m_s) ||
               !cJSON_AddStringToObject(in, "mesh", key.mesh) || !cJSON_AddStringToObject(in, "cache_key", ks);
    if (fail) {
        cJSON_Delete(j);
        return pd_http_problem(req, 500, NULL, NULL, "out of memory");
    }
    return pd_http_send_json(req, 200, j);
}
