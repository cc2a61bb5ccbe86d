/* contact.c — kinematic rigid-sphere contact with Coulomb friction (contact.h; docs/impact.md;
 * Belytschko, Liu & Moran, Nonlinear Finite Elements, 2000, ch. 10). */
#include "polydep/contact.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "polydep/mesh.h"

pd_status pd_contact_out_alloc(pd_contact_out *o, size_t n, pd_error *err)
{
    memset(o, 0, sizeof *o);
    o->idx = malloc((n ? n : 1) * sizeof *o->idx);
    o->jn_r = malloc((n ? n : 1) * 4 * sizeof *o->jn_r);
    if (!o->idx || !o->jn_r) {
        pd_contact_out_free(o);
        return pd_fail(err, PD_ENOMEM, "contact: out of memory for %zu nodes", n);
    }
    o->jn_z = o->jn_r + n;
    o->jt_r = o->jn_r + 2 * n;
    o->jt_z = o->jn_r + 3 * n;
    return PD_OK;
}

void pd_contact_out_free(pd_contact_out *o)
{
    free(o->idx);
    free(o->jn_r);
    memset(o, 0, sizeof *o);
}

/* Normal of node k from the sphere centre and its penetration (> 0 inside). */
static double penetration(const pd_sphere *s, const double *x, double *nr, double *nz)
{
    double dr = x[0], dz = x[1] - s->z_m;
    double d = sqrt(dr * dr + dz * dz);
    if (d < 1e-30) {
        *nr = 0;
        *nz = -1;
        return s->radius_m;
    }
    *nr = dr / d;
    *nz = dz / d;
    return s->radius_m - d;
}

void pd_contact_enforce(pd_sphere *s, pd_contact_nodes *nd, double mu, double dt, pd_contact_out *o)
{
    o->count = 0;
    o->sphere_jn = o->sphere_jt = 0;
    o->max_contact_radius_m = 0;
    const double R = s->radius_m, reach = 1.0000001 * R;
    int fixed = !(s->mass_kg > 0);
    /* candidates inside the sphere's bounding box and inside the sphere */
    for (size_t k = 0; k < nd->n; k++) {
        if (!nd->candidate[k] || (nd->bc[k] & PD_MESH_FIX_Z)) continue;
        const double *x = nd->x + 2 * k;
        if (x[0] > reach || fabs(x[1] - s->z_m) > reach) continue;
        double nr, nz;
        if (penetration(s, x, &nr, &nz) > 0) o->idx[o->count++] = (int)k;
    }
    if (!o->count) return;
    /* One scalar unknown, the sphere's correction dz (docs/impact.md):
     * dz = -sum m p n_z / (M + sum m n_z^2); node moves dx = p + n_z dz along n; drop nodes with dx <= 0. */
    double dz = 0;
    size_t n_act = o->count;
    for (int iter = 0; iter < 4; iter++) {
        double num = 0, den = fixed ? 0 : s->mass_kg;
        for (size_t i = 0; i < n_act; i++) {
            int k = o->idx[i];
            double nr, nz, p = penetration(s, nd->x + 2 * k, &nr, &nz);
            num += nd->m[k] * p * nz;
            den += nd->m[k] * nz * nz;
        }
        dz = fixed ? 0 : -num / den;
        size_t kept = 0;
        for (size_t i = 0; i < n_act; i++) {
            int k = o->idx[i];
            double nr, nz, p = penetration(s, nd->x + 2 * k, &nr, &nz);
            if (p + nz * dz > 0) o->idx[kept++] = k;
        }
        if (kept == n_act) break;
        n_act = kept;
        if (!n_act) break;
    }
    o->count = n_act;
    if (!n_act) return;
    /* normal corrections, evaluated against the sphere before it moves by dz */
    double jn_sphere = 0;
    for (size_t i = 0; i < n_act; i++) {
        int k = o->idx[i];
        double *x = nd->x + 2 * k, *v = nd->v + 2 * k;
        double nr, nz, p = penetration(s, x, &nr, &nz);
        double dx = p + nz * dz;
        double cr = dx * nr, cz = dx * nz;
        if (nd->bc[k] & PD_MESH_FIX_R) cr = 0;
        x[0] += cr;
        x[1] += cz;
        v[0] += cr / dt;
        v[1] += cz / dt;
        o->jn_r[i] = nd->m[k] * cr / dt;
        o->jn_z[i] = nd->m[k] * cz / dt;
        o->jt_r[i] = o->jt_z[i] = 0;
        jn_sphere -= o->jn_z[i];
        if (x[0] > o->max_contact_radius_m) o->max_contact_radius_m = x[0];
    }
    if (!fixed) {
        s->z_m += dz;
        s->v_m_s += dz / dt;
    }
    o->sphere_jn = fixed ? 0 : jn_sphere;
    if (!(mu > 0)) return;
    /* Coulomb friction: impulse to stop tangential slip, capped at mu * normal impulse (docs/impact.md) */
    double jt_sphere = 0;
    for (size_t i = 0; i < n_act; i++) {
        int k = o->idx[i];
        if (nd->bc[k] & PD_MESH_FIX_R) continue; /* axis node: the tangent is radial and v_r = 0 */
        double *x = nd->x + 2 * k, *v = nd->v + 2 * k;
        double nr, nz;
        (void)penetration(s, x, &nr, &nz);
        double tr = -nz, tz = nr; /* tangent in the (r, z) plane */
        double vt = v[0] * tr + (v[1] - s->v_m_s) * tz;
        double m = nd->m[k];
        double inv_meff = 1.0 / m + (fixed ? 0 : tz * tz / s->mass_kg);
        double jt = -vt / inv_meff;
        double jn = hypot(o->jn_r[i], o->jn_z[i]);
        double cap = mu * jn;
        if (fabs(jt) > cap) jt = jt > 0 ? cap : -cap;
        v[0] += jt * tr / m;
        v[1] += jt * tz / m;
        x[0] += dt * jt * tr / m;
        x[1] += dt * jt * tz / m;
        o->jt_r[i] = jt * tr;
        o->jt_z[i] = jt * tz;
        if (!fixed) {
            s->v_m_s -= jt * tz / s->mass_kg;
            s->z_m -= dt * jt * tz / s->mass_kg;
        }
        jt_sphere -= jt * tz;
    }
    o->sphere_jt = fixed ? 0 : jt_sphere;
}
