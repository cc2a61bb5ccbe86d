/* ale.h — arbitrary Lagrangian-Eulerian (ALE) relaxation and conservative remap on a structured quad mesh
 * (docs/impact.md section 3; Benson, CMAME 99 (1992) 235, the operator split of hydrocodes).
 *
 * Lagrangian domain, fixed topology: every few explicit steps the interior nodes are relaxed towards a
 * smoother mesh (the free, contact, outer and bottom boundaries stay where the material put them; axis nodes
 * slide along r = 0), then the state is carried from the old to the new mesh by swept face volumes:
 * element mass and mass-weighted specific quantities through the element faces (donor cell, or second order
 * with a van Leer limited slope), nodal momentum by the half-index shift (HIS) of the element mass fluxes.
 * Both conserve mass, every sum of mass x quantity and the axial momentum to round-off.
 *
 * Grid convention (the one of pd_mesh_graded and pd_mesh_rect): nr x nz nodes, node k = j nr + i (i radial,
 * j axial, both ascending), element e = j (nr - 1) + i with nodes (k, k + 1, k + 1 + nr, k + nr). Positions
 * are interleaved (r, z); volumes are per radian, V = integral of r dA. */
#ifndef PD_ALE_H
#define PD_ALE_H
#include <stddef.h>
#include "polydep/status.h"

typedef struct pd_ale_controls {
    int every_n;         /* remap after every N explicit steps (20; Abaqus/Explicit: 10, it allows 5-100) */
    double move_cap;     /* largest node move per remap, as a fraction of the smallest adjacent element size (0.25) */
    int order;           /* 1: donor cell; 2: van Leer limited second order (2) */
    double zone_r_m;     /* nodes whose reference radius is below this move (<= 0: every node) */
    double zone_depth_m; /* ... and whose reference depth below the top is below this (<= 0: every node) */
} pd_ale_controls;

void pd_ale_controls_defaults(pd_ale_controls *c);

typedef struct pd_ale_grid {
    int nr, nz; /* nodes along r and along z */
} pd_ale_grid;

/* Per-radian volume integral of r dA of the polygon (r[k], z[k]), k = 0..n-1, counter-clockwise positive. */
double pd_ale_polygon_volume(const double *r, const double *z, int n);

/* Relaxation weights from the reference positions x_ref (2 per node): 4 per node (west, east, south, north),
 * the inverse reference edge lengths, so that the reference mesh is a fixed point of the smoother. */
pd_status pd_ale_weights(const pd_ale_grid *g, const double *x_ref, double *w, pd_error *err);

/* Characteristic size of element nd (4 node indices into x): area / longest diagonal, the length of the stable
 * time step. */
double pd_ale_element_size(const double *x, const int nd[4]);

/* One Jacobi sweep of the smoother: each node of movable[k] (1: r and z, 2: z only, on the axis) moves
 * towards the reference-weighted average of its two neighbours along each grid line, along that line only,
 * by at most move_cap times its mean adjacent edge length (moves below 1e-3 of it are skipped), scaled by how
 * far its worst adjacent element has shrunk below 0.8 of its reference size size_ref[e] (full move at 0.5;
 * above 0.8 the node stays Lagrangian). Moves are halved (up to 4 times, then undone) around an element
 * that would fold, get a corner below 0.2 of its mean, or shrink further while below 0.8. Other nodes keep
 * x. The number of nodes that moved goes to *moved. */
void pd_ale_relax(const pd_ale_grid *g, const double *w, const double *size_ref, const unsigned char *movable,
                  const double *x, double move_cap, double *xn, size_t *moved);

/* Remap of element quantities from the mesh x to the mesh xn (same topology). mass[e] (per radian) is
 * updated in place; q[e * nq + c] are nq specific (per unit mass) quantities, updated in place; group[c]
 * names the limiter group of component c (the components of one tensor share one limiter so that a remapped
 * tensor stays a combination of whole tensors). active[e] != 0 marks the elements that may change (any node
 * moved); others are left bit-identical. flux_r (nz - 1) * nr and flux_z nz * (nr - 1) receive the face mass
 * fluxes (positive towards +r / +z). Fails with PD_ENUMERIC if an element would lose its mass. */
pd_status pd_ale_remap_cells(const pd_ale_grid *g, const double *x, const double *xn, int order,
                             const unsigned char *active, size_t nq, const int *group, double *mass, double *q,
                             double *flux_r, double *flux_z, pd_error *err);

/* HIS remap of the nodal velocities v (2 per node) with the element face mass fluxes of pd_ale_remap_cells:
 * m_old / m_new are the nodal masses sum M_e / 4 before / after (m_new must equal m_old + the dual fluxes,
 * which holds when both come from the element masses). fix[k]: bit 1 keeps v_r = 0, bit 2 keeps v_z = 0. */
void pd_ale_remap_nodes(const pd_ale_grid *g, int order, const double *m_old, const double *m_new, const double *flux_r,
                        const double *flux_z, const unsigned char *fix, double *v);

/* Symmetric axisymmetric tensors stored (rr, zz, rz, tt): matrix logarithm (a positive definite) and
 * exponential, by the closed-form 2 x 2 eigenproblem plus the hoop value. */
void pd_ale_sym_log(const double a[4], double out[4]);
void pd_ale_sym_exp(const double h[4], double out[4]);

#endif
