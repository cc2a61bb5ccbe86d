/* critvel_doc.c — the JSON of a powder's critical velocities (critvel_doc.h). */
#include <math.h>
#include "critvel_doc.h"
#include "jsonutil.h"

/* "outcome" and x_key: x (null unless found) added to the object r; 0, or -1 when out of memory. */
static int outcome(cJSON *r, pd_critvel_outcome o, const char *x_key, double x)
{
    int lost = !cJSON_AddStringToObject(r, "outcome", pd_critvel_outcome_str(o));
    return lost || !(o == PD_CRITVEL_FOUND ? cJSON_AddNumberToObject(r, x_key, x) : cJSON_AddNullToObject(r, x_key))
               ? -1
               : 0;
}

pd_status pd_critvel_doc_powder(cJSON *doc, const pd_psd *psd, const pd_psd_node *nodes,
                                const pd_critvel_powder_result *r, pd_error *err)
{
    cJSON *ps = cJSON_AddObjectToObject(doc, "psd");
    int lost = !ps || !cJSON_AddNumberToObject(ps, "d50_um", 1e6 * pd_psd_quantile_m(psd, 0.5)) ||
               !cJSON_AddNumberToObject(ps, "gsd", exp(psd->sigma_ln)) ||
               !cJSON_AddNumberToObject(ps, "nodes", (double)r->n_nodes);
    lost |= !cJSON_AddStringToObject(doc, "mass_fraction_method",
                                     "each equal-mass size slice's critical velocity; the deposited mass fraction "
                                     "F(v) is (k - 1/2)/n at the k-th lowest of them and linear between "
                                     "(docs/critical-velocity.md sec. 5)");
    cJSON *sizes = cJSON_AddArrayToObject(doc, "sizes");
    lost |= !sizes;
    for (size_t i = 0; !lost && i < r->n_nodes; i++) {
        cJSON *row = cJSON_CreateObject();
        lost |= pd_json_add(sizes, NULL, row) ||
                !cJSON_AddNumberToObject(row, "diameter_um", 1e6 * nodes[i].diameter_m) ||
                !cJSON_AddNumberToObject(row, "mass_fraction", nodes[i].mass_fraction) ||
                outcome(row, r->node_outcome[i], "critical_velocity_m_s", r->node_x_crit[i]);
    }
    cJSON *fr = cJSON_AddArrayToObject(doc, "mass_fraction_velocities");
    lost |= !fr;
    for (size_t i = 0; !lost && i < r->n_fractions; i++) {
        cJSON *row = cJSON_CreateObject();
        lost |= pd_json_add(fr, NULL, row) || !cJSON_AddNumberToObject(row, "mass_fraction", r->fraction[i]) ||
                outcome(row, r->fraction_outcome[i], "velocity_m_s", r->fraction_x[i]);
    }
    return lost ? pd_fail(err, PD_ENOMEM, "out of memory writing the powder's critical velocities") : PD_OK;
}
