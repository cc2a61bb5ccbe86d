/* jsonutil.c — cJSON helpers (jsonutil.h). */
#include "jsonutil.h"

int pd_json_add(cJSON *container, const char *name, cJSON *item)
{
    cJSON_bool ok = container && item &&
                    (name ? cJSON_AddItemToObject(container, name, item) : cJSON_AddItemToArray(container, item));
    if (!ok) cJSON_Delete(item);
    return ok ? 0 : -1;
}

cJSON *pd_json_impact_energy(const pd_impact_energy *e)
{
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddNumberToObject(o, "t_s", e->t_s);
    cJSON_AddNumberToObject(o, "kinetic_particle_j", e->kinetic_particle_j);
    cJSON_AddNumberToObject(o, "kinetic_substrate_j", e->kinetic_substrate_j);
    cJSON_AddNumberToObject(o, "strain_j", e->strain_j);
    cJSON_AddNumberToObject(o, "plastic_j", e->plastic_j);
    cJSON_AddNumberToObject(o, "artificial_j", e->artificial_j);
    cJSON_AddNumberToObject(o, "viscous_j", e->viscous_j);
    cJSON_AddNumberToObject(o, "friction_j", e->friction_j);
    cJSON_AddNumberToObject(o, "contact_j", e->contact_j);
    cJSON_AddNumberToObject(o, "remap_j", e->remap_j);
    cJSON_AddNumberToObject(o, "total_j", e->total_j);
    return o;
}

int pd_json_add_pair(cJSON *obj, const char *name, double a, double b)
{
    cJSON *p = cJSON_CreateArray();
    if (!p || pd_json_add(p, NULL, cJSON_CreateNumber(a)) || pd_json_add(p, NULL, cJSON_CreateNumber(b))) {
        cJSON_Delete(p);
        return -1;
    }
    return pd_json_add(obj, name, p);
}

int pd_json_move_members(cJSON *dst, cJSON *src)
{
    int lost = 0;
    while (src && src->child) {
        cJSON *it = cJSON_DetachItemViaPointer(src, src->child);
        if (!dst || !cJSON_AddItemToObject(dst, it->string, it)) {
            cJSON_Delete(it);
            lost = 1;
        }
    }
    cJSON_Delete(src);
    return lost ? -1 : 0;
}
