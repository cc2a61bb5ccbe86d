/* mesh.c — graded and uniform structured quad meshes for the axisymmetric impact model (mesh.h). */
#include "polydep/mesh.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PD_MESH_MAX_1D 4000

/* 1-D node positions from 0 to length: uniform h up to fine, then sizes h*g^k scaled to end at length.
 * Fills pos (capacity PD_MESH_MAX_1D + 1) and returns the number of nodes, or 0 if too many. */
static int grade_1d(double length, double h, double fine, double g, double *pos)
{
    int n = 0;
    if (fine > length) fine = length;
    int nf = (int)ceil(fine / h - 1e-9);
    if (nf < 1) nf = 1;
    if (nf > PD_MESH_MAX_1D) return 0;
    double hf = fine / nf;
    pos[n++] = 0.0;
    for (int i = 1; i <= nf; i++)
        pos[n++] = hf * i;
    double rest = length - fine;
    if (rest <= 1e-12 * length) return n;
    /* graded sizes hf*g, hf*g^2, ... until they cover the rest, then scaled down to fit exactly */
    double sizes[PD_MESH_MAX_1D], sum = 0.0, s = hf;
    int ng = 0;
    while (sum < rest) {
        s *= g;
        if (ng >= PD_MESH_MAX_1D || n + ng >= PD_MESH_MAX_1D) return 0;
        sizes[ng++] = s;
        sum += s;
    }
    /* drop the last one if that brings the scaled sizes closer to a smooth continuation */
    if (ng > 1 && sum - rest > 0.5 * sizes[ng - 1]) {
        sum -= sizes[--ng];
    }
    double scale = rest / sum, at = fine;
    for (int k = 0; k < ng; k++) {
        at += sizes[k] * scale;
        pos[n++] = at;
    }
    pos[n - 1] = length;
    return n;
}

static pd_status alloc_mesh(pd_mesh *m, size_t nn, size_t ne, pd_error *err)
{
    memset(m, 0, sizeof *m);
    m->r_m = malloc(nn * sizeof *m->r_m);
    m->z_m = malloc(nn * sizeof *m->z_m);
    m->flags = calloc(nn, 1);
    m->conn = malloc(4 * ne * sizeof *m->conn);
    if (!m->r_m || !m->z_m || !m->flags || !m->conn) {
        pd_mesh_free(m);
        return pd_fail(err, PD_ENOMEM, "mesh: out of memory for %zu nodes", nn);
    }
    m->n_nodes = nn;
    m->n_elems = ne;
    return PD_OK;
}

/* Tensor-product mesh from 1-D positions rs (nr nodes) and zs (nz nodes, ascending). */
static pd_status tensor_mesh(const double *rs, int nr, const double *zs, int nz, pd_mesh *m, pd_error *err)
{
    pd_status rc = alloc_mesh(m, (size_t)nr * (size_t)nz, (size_t)(nr - 1) * (size_t)(nz - 1), err);
    if (rc) return rc;
    m->nr = nr;
    m->nz = nz;
    for (int j = 0; j < nz; j++)
        for (int i = 0; i < nr; i++) {
            size_t k = (size_t)j * (size_t)nr + (size_t)i;
            m->r_m[k] = rs[i];
            m->z_m[k] = zs[j];
        }
    size_t e = 0;
    for (int j = 0; j + 1 < nz; j++)
        for (int i = 0; i + 1 < nr; i++) {
            int a = j * nr + i;
            m->conn[4 * e + 0] = a;
            m->conn[4 * e + 1] = a + 1;
            m->conn[4 * e + 2] = a + 1 + nr;
            m->conn[4 * e + 3] = a + nr;
            e++;
        }
    return PD_OK;
}

pd_status pd_mesh_spec_for_level(pd_mesh_level level, double radius, double width_radii, double depth_radii,
                                 pd_mesh_spec *spec, pd_error *err)
{
    if (!(radius > 0) || !(width_radii >= 2) || !(depth_radii >= 2))
        return pd_fail(err, PD_EINVAL, "mesh: need radius > 0 and a block of at least 2 x 2 radii (got %g x %g)",
                       width_radii, depth_radii);
    double per_radius;
    switch (level) {
    case PD_MESH_COARSE:
        per_radius = 8;
        break;
    case PD_MESH_STANDARD:
        per_radius = 12;
        break;
    case PD_MESH_FINE:
        per_radius = 24;
        break;
    default:
        return pd_fail(err, PD_EINVAL, "mesh: unknown fidelity level %d", (int)level);
    }
    spec->width_m = width_radii * radius;
    spec->depth_m = depth_radii * radius;
    spec->h_fine_m = radius / per_radius;
    spec->fine_width_m = 1.5 * radius;
    spec->fine_depth_m = 1.5 * radius;
    spec->growth = level == PD_MESH_COARSE ? 1.3 : 1.2;
    return PD_OK;
}

pd_status pd_mesh_graded(const pd_mesh_spec *s, pd_mesh *m, pd_error *err)
{
    if (!(s->width_m > 0) || !(s->depth_m > 0) || !(s->h_fine_m > 0) || !(s->growth >= 1.0) ||
        s->h_fine_m > 0.5 * s->width_m || s->h_fine_m > 0.5 * s->depth_m)
        return pd_fail(err, PD_EINVAL, "mesh: inconsistent spec (width %g m, depth %g m, h %g m, growth %g)",
                       s->width_m, s->depth_m, s->h_fine_m, s->growth);
    static const size_t cap = PD_MESH_MAX_1D + 1;
    double *rs = malloc(cap * sizeof *rs), *zd = malloc(cap * sizeof *zd), *zs = malloc(cap * sizeof *zs);
    pd_status rc = PD_OK;
    if (!rs || !zd || !zs) {
        rc = pd_fail(err, PD_ENOMEM, "mesh: out of memory");
        goto out;
    }
    double g = s->growth > 1.0 ? s->growth : 1.0 + 1e-9;
    int nr = grade_1d(s->width_m, s->h_fine_m, s->fine_width_m, g, rs);
    int nz = grade_1d(s->depth_m, s->h_fine_m, s->fine_depth_m, g, zd);
    if (nr < 2 || nz < 2) {
        rc = pd_fail(err, PD_EINVAL, "mesh: more than %d elements along one side; use a coarser level", PD_MESH_MAX_1D);
        goto out;
    }
    /* depth positions measured down from the surface; z ascending from -D to 0 */
    for (int j = 0; j < nz; j++)
        zs[j] = -zd[nz - 1 - j];
    zs[nz - 1] = 0.0;
    rc = tensor_mesh(rs, nr, zs, nz, m, err);
    if (rc) goto out;
    m->h_contact_m = s->h_fine_m;
    for (int j = 0; j < nz; j++)
        for (int i = 0; i < nr; i++) {
            unsigned char f = 0;
            if (i == 0) f |= PD_MESH_FIX_R;
            if (j == 0) f |= PD_MESH_FIX_R | PD_MESH_FIX_Z;
            if (j == nz - 1 || i == nr - 1) f |= PD_MESH_SURFACE;
            m->flags[(size_t)j * (size_t)nr + (size_t)i] = f;
        }
out:
    free(rs);
    free(zd);
    free(zs);
    return rc;
}

pd_status pd_mesh_rect(int nr, int nz, double r0, double width, double z0, double height, pd_mesh *m, pd_error *err)
{
    if (nr < 1 || nz < 1 || nr > PD_MESH_MAX_1D || nz > PD_MESH_MAX_1D || !(width > 0) || !(height > 0) || r0 < 0)
        return pd_fail(err, PD_EINVAL, "mesh: bad rectangle %d x %d, %g x %g m at r0 %g", nr, nz, width, height, r0);
    double *rs = malloc((size_t)(nr + 1) * sizeof *rs), *zs = malloc((size_t)(nz + 1) * sizeof *zs);
    if (!rs || !zs) {
        free(rs);
        free(zs);
        return pd_fail(err, PD_ENOMEM, "mesh: out of memory");
    }
    for (int i = 0; i <= nr; i++)
        rs[i] = r0 + width * i / nr;
    for (int j = 0; j <= nz; j++)
        zs[j] = z0 + height * j / nz;
    pd_status rc = tensor_mesh(rs, nr + 1, zs, nz + 1, m, err);
    free(rs);
    free(zs);
    if (rc) return rc;
    m->h_contact_m = fmin(width / nr, height / nz);
    for (int j = 0; j <= nz; j++)
        for (int i = 0; i <= nr; i++) {
            unsigned char f = 0;
            int axis = (i == 0 && r0 == 0.0);
            if (axis) f |= PD_MESH_FIX_R;
            if ((i == 0 && !axis) || i == nr || j == 0 || j == nz) f |= PD_MESH_SURFACE;
            m->flags[(size_t)j * (size_t)(nr + 1) + (size_t)i] = f;
        }
    return PD_OK;
}

void pd_mesh_free(pd_mesh *m)
{
    if (!m) return;
    free(m->r_m);
    free(m->z_m);
    free(m->conn);
    free(m->flags);
    memset(m, 0, sizeof *m);
}
