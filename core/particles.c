/* particles.c — particle presets. Densities at room temperature in g/cm3: Cu and Sn as the seed paper
 * used them (Table 1, ../shared/data/paper_table1_powders.csv), the others from element tables as
 * collected in research/coldspray.md section 5. */
#include <string.h>
#include "particles.h"

#define TABLE1 "seed paper Table 1 (Tsai et al., Surf. Coat. Technol. 2024)"
#define ELEMENTS "element tables, research/coldspray.md sec. 5 (Bowserinator/Periodic-Table-JSON)"

static const pd_particle presets[] = {
    {"Cu", "copper", 8.96, TABLE1},       {"Sn", "tin", 7.31, TABLE1},       {"Al", "aluminium", 2.70, ELEMENTS},
    {"Zn", "zinc", 7.134, ELEMENTS},      {"Ni", "nickel", 8.912, ELEMENTS}, {"Ti", "titanium", 4.54, ELEMENTS},
    {"Ag", "silver", 10.501, ELEMENTS},   {"Fe", "iron", 7.874, ELEMENTS},   {"W", "tungsten", 19.25, ELEMENTS},
    {"Mg", "magnesium", 1.738, ELEMENTS},
};

const pd_particle *pd_particle_find(const char *id)
{
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++)
        if (strcmp(presets[i].id, id) == 0) return &presets[i];
    return NULL;
}

const pd_particle *pd_particle_all(size_t *n)
{
    *n = sizeof presets / sizeof presets[0];
    return presets;
}
