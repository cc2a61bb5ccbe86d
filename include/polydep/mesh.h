/* mesh.h — structured meshes of 4-node axisymmetric quads in the (r, z) half-plane (docs/impact.md).
 *
 * The impact substrate occupies r in [0, W], z in [-D, 0] (z = 0 is the free top surface the sphere hits):
 * uniform elements of size h in a fine zone under the contact, geometrically graded outside it. The axis
 * nodes (r = 0) get PD_MESH_FIX_R, the bottom nodes (z = -D) PD_MESH_FIX_R | PD_MESH_FIX_Z; the outer side is
 * free. Elements are numbered counter-clockwise in (r, z). Coordinates are reference coordinates in m. */
#ifndef PD_MESH_H
#define PD_MESH_H
#include <stddef.h>
#include "polydep/impact.h"
#include "polydep/status.h"

#define PD_MESH_FIX_R 1u   /* v_r = 0 (axis, bottom) */
#define PD_MESH_FIX_Z 2u   /* v_z = 0 (bottom) */
#define PD_MESH_SURFACE 4u /* on the free boundary: a contact candidate from the start */

typedef struct pd_mesh {
    size_t n_nodes, n_elems;
    double *r_m, *z_m;    /* n_nodes reference coordinates */
    int *conn;            /* 4 * n_elems node indices, counter-clockwise */
    unsigned char *flags; /* n_nodes PD_MESH_* bits */
    double h_contact_m;   /* element size in the fine zone */
    int nr, nz;           /* structured: nr x nz nodes, node k = j nr + i, element j (nr - 1) + i (ale.h) */
} pd_mesh;

/* A graded block. All lengths in m. */
typedef struct pd_mesh_spec {
    double width_m, depth_m;           /* block size */
    double h_fine_m;                   /* element size under the contact */
    double fine_width_m, fine_depth_m; /* extent of the uniform fine zone */
    double growth;                     /* size ratio of neighbouring graded elements (> 1) */
} pd_mesh_spec;

/* The fidelity levels: element size under the contact h = R/8 (coarse), R/16 (standard), R/32 (fine), a
 * fine zone 1.5 R wide and 1.5 R deep, growth 1.15 outside it (coarse 1.25). */
pd_status pd_mesh_spec_for_level(pd_mesh_level level, double particle_radius_m, double width_radii, double depth_radii,
                                 pd_mesh_spec *spec, pd_error *err);

pd_status pd_mesh_graded(const pd_mesh_spec *spec, pd_mesh *mesh, pd_error *err);

/* A uniform nr x nz block r in [r0, r0 + width], z in [z0, z0 + height] with no boundary conditions except
 * PD_MESH_FIX_R on r = 0 if r0 == 0; every non-axis boundary node is PD_MESH_SURFACE (rods, patch tests). */
pd_status pd_mesh_rect(int nr, int nz, double r0_m, double width_m, double z0_m, double height_m, pd_mesh *mesh,
                       pd_error *err);

void pd_mesh_free(pd_mesh *mesh);

#endif
