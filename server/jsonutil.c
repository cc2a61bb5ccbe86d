/* jsonutil.c — cJSON helpers (jsonutil.h). */
#include "jsonutil.h"

int pd_json_add(cJSON *container, const char *name, cJSON *item)
{
    cJSON_bool ok = container && item &&
                    (name ? cJSON_AddItemToObject(container, name, item) : cJSON_AddItemToArray(container, item));
    if (!ok) cJSON_Delete(item);
    return ok ? 0 : -1;
}
