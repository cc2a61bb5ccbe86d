/* grid.h — the points of a map and their shards, for `polydep map --grid SPEC --shard i/N`.
 *
 * SPEC is a list of axes separated by ';':  v=200:1000:25;d=10:50:5;p=Cu,Al,Sn
 *   v=    impact velocities in m/s
 *   d=    particle diameters in um
 *   p=    particle presets by id (Cu, Sn, ...), or rho= particle densities in g/cm3 (exactly one of them)
 * Each axis is a comma-separated list (300,450,600) or a range start:stop:step with stop included.
 * Values are converted to SI here, once. The points are numbered k = (ip * n_d + id) * n_v + iv
 * (velocity fastest); shard i of N holds the points with k % N == i, "every Nth point". */
#ifndef PD_GRID_H
#define PD_GRID_H
#include <stddef.h>
#include "polydep/status.h"

#define PD_GRID_ID_MAX 16
#define PD_GRID_AXIS_MAX 100000 /* values per axis */
#define PD_GRID_POINTS_MAX 10000000L

typedef struct pd_grid {
    double *velocity_m_s;
    size_t n_velocity;
    double *diameter_m;
    size_t n_diameter;
    /* particles: ids (p=, resolved to densities by the caller) or "" with densities given (rho=) */
    char (*particle_id)[PD_GRID_ID_MAX];
    double *density_kg_m3;
    size_t n_particle;
} pd_grid;

typedef struct pd_grid_point {
    long index;
    double velocity_m_s, diameter_m, density_kg_m3;
    const char *particle_id; /* "" for a rho= axis */
} pd_grid_point;

/* Parse SPEC into g (free with pd_grid_free). Densities of p= ids are left 0: set them with
 * pd_grid_resolve. */
pd_status pd_grid_parse(const char *spec, pd_grid *g, pd_error *err);
/* Fill the densities of a p= axis: lookup(id) returns kg/m3, or <= 0 when the id is unknown. */
pd_status pd_grid_resolve(pd_grid *g, double (*lookup)(const char *id), pd_error *err);
void pd_grid_free(pd_grid *g);

long pd_grid_count(const pd_grid *g);
/* Point k (0 <= k < pd_grid_count). */
void pd_grid_point_at(const pd_grid *g, long k, pd_grid_point *out);

/* Parse "i/N" (0 <= i < N <= 100000). */
pd_status pd_grid_shard_parse(const char *s, long *index, long *count, pd_error *err);
/* Number of points of shard index/count. */
long pd_grid_shard_size(const pd_grid *g, long index, long count);

#endif
