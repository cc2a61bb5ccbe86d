/* particles.h — particle (powder) presets: the metals a user can name instead of giving a density. */
#ifndef PD_PARTICLES_H
#define PD_PARTICLES_H
#include <stddef.h>

typedef struct pd_particle {
    const char *id;       /* chemical symbol, "Cu" */
    const char *name;     /* "copper" */
    double density_g_cm3; /* room temperature */
    const char *source;   /* where the density comes from */
} pd_particle;

/* The preset with this id (case-sensitive, "Cu"), or NULL. */
const pd_particle *pd_particle_find(const char *id);
/* All presets, *n of them. */
const pd_particle *pd_particle_all(size_t *n);

#endif
