/* jsonutil.h — cJSON helpers for out-of-memory safety (issue 8, found by the allocation torture test).
 *
 * cJSON_AddItemToArray/Object do not take ownership when they fail (NULL container, or an allocation for
 * the member name), so `cJSON_AddItemToArray(a, cJSON_Create...())` leaks the item when memory runs out. */
#ifndef PD_JSONUTIL_H
#define PD_JSONUTIL_H
#include <cjson/cJSON.h>

/* Add item to container (an object member when name is non-NULL, else an array element), or delete it.
 * 0 when added, -1 when not (item is gone either way). */
int pd_json_add(cJSON *container, const char *name, cJSON *item);

#endif
