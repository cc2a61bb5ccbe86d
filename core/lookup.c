/* lookup.c — exact hit or trilinear interpolation inside a precomputed grid (lookup.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "jobs.h"
#include "lookup.h"

const char *pd_source_str(pd_source s)
{
    switch (s) {
    case PD_SOURCE_CACHE:
        return "cache";
    case PD_SOURCE_INTERPOLATED:
        return "interpolated";
    case PD_SOURCE_SOLVER:
        return "solver";
    default:
        return "none";
    }
}

static double lerp_t(long x, long lo, long hi)
{
    return hi > lo ? (double)(x - lo) / (double)(hi - lo) : 0.0;
}

/* On an ascending axis a[0..n): the values at or below (lo) and at or above (hi) x. 0 when x is outside. */
static int bracket_axis(const long *a, size_t n, long x, long *lo, long *hi)
{
    *lo = *hi = -1;
    for (size_t i = 0; i < n; i++) {
        if (a[i] <= x) *lo = a[i];
        if (a[i] >= x && *hi < 0) *hi = a[i];
    }
    return *lo >= 0 && *hi >= 0;
}

/* Trilinear interpolation in (velocity, density, diameter) over box b around k: *done = 1 with out and ip
 * filled, 0 when a corner is not cached, has no eta (perforated, unfinished) or the box is too large. */
static pd_status interpolate_box(pd_cache *c, const pd_cache_key *k, pd_cache_bracket b, pd_cache_result *out,
                                 pd_interp *ip, int *done, pd_error *err)
{
    pd_status rc;
    *done = 0;
    if (b.velocity_hi - b.velocity_lo > PD_LOOKUP_INTERP_MAX_VELOCITY_M_S ||
        b.density_hi - b.density_lo > PD_LOOKUP_INTERP_MAX_DENSITY_KG_M3 ||
        b.diameter_hi - b.diameter_lo > PD_LOOKUP_INTERP_MAX_DIAMETER_NM)
        return PD_OK;
    double tv = lerp_t(k->velocity_m_s, b.velocity_lo, b.velocity_hi);
    double tr = lerp_t(k->density_kg_m3, b.density_lo, b.density_hi);
    double td = lerp_t(k->diameter_nm, b.diameter_lo, b.diameter_hi);
    double eta = 0, pen = 0, crater = 0, contact = 0, eroded = 0, lo = INFINITY, hi = -INFINITY;
    int corners = 0;
    for (int iv = 0; iv < 2; iv++)
        for (int ir = 0; ir < 2; ir++)
            for (int id = 0; id < 2; id++) {
                double w = (iv ? tv : 1 - tv) * (ir ? tr : 1 - tr) * (id ? td : 1 - td);
                /* a degenerate axis has lo == hi: visit it once */
                if ((iv && b.velocity_hi == b.velocity_lo) || (ir && b.density_hi == b.density_lo) ||
                    (id && b.diameter_hi == b.diameter_lo))
                    continue;
                pd_cache_key ck = *k;
                ck.velocity_m_s = iv ? b.velocity_hi : b.velocity_lo;
                ck.density_kg_m3 = ir ? b.density_hi : b.density_lo;
                ck.diameter_nm = id ? b.diameter_hi : b.diameter_lo;
                pd_cache_result r;
                int found = 0;
                if ((rc = pd_cache_get(c, &ck, &r, &found, err))) return rc;
                if (!found) return PD_OK;
                if (!pd_cache_result_has_eta(&r)) { /* a perforated or unfinished corner: nothing to interpolate */
                    pd_cache_result_free(&r);
                    return PD_OK;
                }
                eta += w * r.eta;
                pen += w * r.max_penetration_m;
                crater += w * r.crater_radius_m;
                contact += w * r.contact_time_s;
                eroded += w * r.eroded_volume_m3;
                lo = fmin(lo, r.eta);
                hi = fmax(hi, r.eta);
                corners++;
                pd_cache_result_free(&r);
            }
    if (corners < 2) return PD_OK; /* a single point is an exact hit, handled before */
    memset(out, 0, sizeof *out);
    out->eta = eta;
    /* Vr from eta and the query's velocity, by the paper's Eq. 4 */
    out->rebound_velocity_m_s = (double)k->velocity_m_s * sqrt(fmax(0, 1 - eta));
    snprintf(out->end_reason, sizeof out->end_reason, "interpolated");
    out->max_penetration_m = pen;
    out->crater_radius_m = crater;
    out->contact_time_s = contact;
    out->eroded_volume_m3 = eroded;
    out->energy_json = strdup("{}");
    if (!out->energy_json) return PD_OK; /* as a miss: the point is solved instead */
    ip->corners = corners;
    ip->error_estimate = 0.5 * (hi - lo);
    ip->box = b;
    *done = 1;
    return PD_OK;
}

/* Interpolation inside a precomputed grid: the box is a cell of the axes of a map job (newest first) that
 * holds k, so an unrelated cached point never changes which corners are used. */
static pd_status interpolate(pd_cache *c, const pd_cache_key *k, pd_cache_result *out, pd_interp *ip, int *done,
                             pd_error *err)
{
    pd_map_axes *grids = NULL;
    size_t n = 0;
    *done = 0;
    pd_status rc = pd_job_map_grids(c, k, &grids, &n, err);
    for (size_t i = 0; rc == PD_OK && !*done && i < n; i++) {
        const pd_map_axes *g = &grids[i];
        pd_cache_bracket b;
        if (bracket_axis(g->velocity_m_s, g->nv, k->velocity_m_s, &b.velocity_lo, &b.velocity_hi) &&
            bracket_axis(g->density_kg_m3, g->nr, k->density_kg_m3, &b.density_lo, &b.density_hi) &&
            bracket_axis(g->diameter_nm, g->nd, k->diameter_nm, &b.diameter_lo, &b.diameter_hi))
            rc = interpolate_box(c, k, b, out, ip, done, err);
    }
    free(grids);
    return rc;
}

pd_status pd_lookup_point(pd_cache *c, const pd_cache_key *k, int allow_interpolation, pd_cache_result *r,
                          pd_source *source, pd_interp *ip, pd_error *err)
{
    int found = 0;
    *source = PD_SOURCE_NONE;
    pd_status rc = pd_cache_get(c, k, r, &found, err);
    if (rc) return rc;
    if (found) {
        *source = PD_SOURCE_CACHE;
        return PD_OK;
    }
    if (!allow_interpolation) return PD_OK;
    if ((rc = interpolate(c, k, r, ip, &found, err))) return rc;
    if (found) *source = PD_SOURCE_INTERPOLATED;
    return PD_OK;
}
