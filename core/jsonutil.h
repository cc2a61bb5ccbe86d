/* jsonutil.h — cJSON helpers for out-of-memory safety (issue 8, found by the allocation torture test).
 *
 * cJSON_AddItemToArray/Object do not take ownership when they fail (NULL container, or an allocation for
 * the member name), so `cJSON_AddItemToArray(a, cJSON_Create...())` leaks the item when memory runs out. */
#ifndef PD_JSONUTIL_H
#define PD_JSONUTIL_H
#include <cjson/cJSON.h>
#include "polydep/impact.h"

/* Add item to container (an object member when name is non-NULL, else an array element), or delete it.
 * 0 when added, -1 when not (item is gone either way). */
int pd_json_add(cJSON *container, const char *name, cJSON *item);

/* Move every member of the object src into dst (in order) and delete src. A member that cannot be added
 * (out of memory) is deleted. 0, or -1 when one was lost. */
int pd_json_move_members(cJSON *dst, cJSON *src);

/* Add name: [a, b] to obj (an interval, a bracket). 0, or -1 when out of memory. */
int pd_json_add_pair(cJSON *obj, const char *name, double a, double b);

/* The energies of an impact (J, whole 360 degree model) as one object, the same field names everywhere:
 * the CLI summary, the cache's energy_json column and the API's details. NULL when out of memory. */
cJSON *pd_json_impact_energy(const pd_impact_energy *e);

#endif
