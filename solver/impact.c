/* impact.c — one rigid sphere on a polymer block (impact.h): mesh, explicit FE loop, termination, eta.
 * Method: docs/impact.md; eta is the seed paper's Eq. 4. */
#include "polydep/impact.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "polydep/ale.h"
#include "polydep/fe.h"
#include "polydep/mesh.h"

#define PD_PI 3.141592653589793

void pd_impact_input_defaults(pd_impact_input *in)
{
    memset(in, 0, sizeof *in);
    in->failure_strain = 1.0;
    in->friction = 0.25;
    in->width_radii = 5;
    in->depth_radii = 0; /* automatic: 5 R or deeper with the expected penetration */
    in->time_limit_d_over_v = 8;
    in->mesh = PD_MESH_STANDARD;
}

const char *pd_impact_end_str(pd_impact_end e)
{
    switch (e) {
    case PD_END_SEPARATED:
        return "separated";
    case PD_END_EMBEDDED:
        return "embedded";
    case PD_END_TIME_LIMIT:
        return "time_limit";
    case PD_END_PERFORATED:
        return "perforated";
    case PD_END_UNFINISHED:
        return "unfinished";
    }
    return "unknown";
}

const char *pd_impact_method_str(pd_impact_method m)
{
    switch (m) {
    case PD_METHOD_ALE:
        return "ale";
    case PD_METHOD_EROSION:
        return "erosion";
    }
    return "unknown";
}

pd_status pd_impact_method_parse(const char *s, pd_impact_method *out)
{
    static const pd_impact_method all[] = {PD_METHOD_ALE, PD_METHOD_EROSION};
    for (size_t i = 0; s && i < 2; i++)
        if (strcmp(s, pd_impact_method_str(all[i])) == 0) {
            *out = all[i];
            return PD_OK;
        }
    return PD_EINVAL;
}

const char *pd_mesh_level_str(pd_mesh_level m)
{
    switch (m) {
    case PD_MESH_COARSE:
        return "coarse";
    case PD_MESH_STANDARD:
        return "standard";
    case PD_MESH_FINE:
        return "fine";
    }
    return "unknown";
}

pd_status pd_mesh_level_parse(const char *s, pd_mesh_level *out)
{
    static const pd_mesh_level all[] = {PD_MESH_COARSE, PD_MESH_STANDARD, PD_MESH_FINE};
    for (size_t i = 0; s && i < 3; i++)
        if (strcmp(s, pd_mesh_level_str(all[i])) == 0) {
            *out = all[i];
            return PD_OK;
        }
    return PD_EINVAL;
}

void pd_impact_result_free(pd_impact_result *r)
{
    if (!r) return;
    free(r->history);
    free(r->crater_r_m);
    free(r->crater_z_m);
    r->history = NULL;
    r->crater_r_m = r->crater_z_m = NULL;
    r->n_history = r->n_crater = 0;
}

/* The top row of the structured mesh (node k = j nr + i, j = nz - 1 is z = 0) at the current positions. */
static pd_status keep_crater(pd_fe *fe, const pd_mesh *mesh, pd_impact_result *out, pd_error *err)
{
    pd_fe_nodes nodes;
    pd_fe_nodes_view(fe, &nodes);
    size_t nr = (size_t)mesh->nr, top = (size_t)(mesh->nz - 1) * nr;
    out->crater_r_m = malloc(nr * sizeof *out->crater_r_m);
    out->crater_z_m = malloc(nr * sizeof *out->crater_z_m);
    if (!out->crater_r_m || !out->crater_z_m)
        return pd_fail(err, PD_ENOMEM, "impact: out of memory for the crater profile");
    for (size_t i = 0; i < nr; i++) {
        out->crater_r_m[i] = nodes.x[2 * (top + i)];
        out->crater_z_m[i] = nodes.x[2 * (top + i) + 1];
    }
    out->n_crater = nr;
    return PD_OK;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static pd_status validate(const pd_impact_input *in, pd_error *err)
{
    if (!(in->particle_density_kg_m3 > 0 && in->particle_density_kg_m3 < 1e5))
        return pd_fail(err, PD_EINVAL, "particle density must be in (0, 1e5) kg/m3, got %g",
                       in->particle_density_kg_m3);
    if (!(in->particle_diameter_m > 1e-8 && in->particle_diameter_m < 1e-2))
        return pd_fail(err, PD_EINVAL, "particle diameter must be in (1e-8, 1e-2) m, got %g", in->particle_diameter_m);
    if (!(in->velocity_m_s > 0 && in->velocity_m_s < 1e4))
        return pd_fail(err, PD_EINVAL, "impact velocity must be in (0, 1e4) m/s, got %g", in->velocity_m_s);
    if (!(in->substrate_density_kg_m3 > 0 && in->substrate_density_kg_m3 < 1e5))
        return pd_fail(err, PD_EINVAL, "substrate density must be in (0, 1e5) kg/m3, got %g",
                       in->substrate_density_kg_m3);
    if (!(in->friction >= 0 && in->friction <= 10))
        return pd_fail(err, PD_EINVAL, "friction coefficient must be in [0, 10], got %g", in->friction);
    if (!(in->width_radii >= 2 && in->width_radii <= 50 &&
          (in->depth_radii == 0 || (in->depth_radii >= 2 && in->depth_radii <= 50))))
        return pd_fail(err, PD_EINVAL,
                       "substrate width and depth must be 2..50 particle radii (depth 0: automatic), "
                       "got %g x %g",
                       in->width_radii, in->depth_radii);
    if (in->method != PD_METHOD_ALE && in->method != PD_METHOD_EROSION)
        return pd_fail(err, PD_EINVAL, "method must be ale or erosion (got %d)", (int)in->method);
    if (!(in->time_limit_d_over_v > 0 && in->time_limit_d_over_v <= 1000))
        return pd_fail(err, PD_EINVAL, "time limit must be in (0, 1000] diameters/velocity, got %g",
                       in->time_limit_d_over_v);
    if (!isfinite(in->failure_strain)) return pd_fail(err, PD_EINVAL, "failure strain must be finite");
    return PD_OK;
}

static pd_status push_history(pd_impact_result *out, size_t *cap, const pd_impact_energy *e, pd_error *err)
{
    if (out->n_history == *cap) {
        size_t nc = *cap ? 2 * *cap : 256;
        pd_impact_energy *h = realloc(out->history, nc * sizeof *h);
        if (!h) return pd_fail(err, PD_ENOMEM, "impact: out of memory for the energy history");
        out->history = h;
        *cap = nc;
    }
    out->history[out->n_history++] = *e;
    return PD_OK;
}

/* Energy guards (docs/impact.md section 5): the booked losses must not turn into sources and the total must
 * stay within 1 % of the initial kinetic energy; otherwise the answer is not to be trusted. */
static pd_status energy_guard(const pd_impact_energy *e, double ke0, double t, pd_error *err)
{
    static const double neg_tol = 5e-3, total_tol = 1e-2;
    const struct {
        const char *name;
        double v;
    } terms[] = {{"contact", e->contact_j},
                 {"artificial (hourglass)", e->artificial_j},
                 {"friction", e->friction_j},
                 {"viscous", e->viscous_j},
                 {"remap", e->remap_j}};
    for (size_t i = 0; i < sizeof terms / sizeof terms[0]; i++)
        if (!(terms[i].v >= -neg_tol * ke0))
            return pd_fail(err, PD_ENUMERIC,
                           "impact: the %s energy went negative (%.3g of the initial kinetic energy) at t = %.3g s: "
                           "the run is not trustworthy; try a finer mesh or the other method",
                           terms[i].name, terms[i].v / ke0, t);
    double d = (e->total_j - ke0) / ke0;
    if (!(fabs(d) <= total_tol))
        return pd_fail(err, PD_ENUMERIC,
                       "impact: the total energy left the initial kinetic energy by %+.3g of it at t = %.3g s (kinetic "
                       "%.3g, strain %.3g, plastic %.3g, contact %.3g, remap %.3g of KE0): numerical instability",
                       d, t, (e->kinetic_particle_j + e->kinetic_substrate_j) / ke0, e->strain_j / ke0,
                       e->plastic_j / ke0, e->contact_j / ke0, e->remap_j / ke0);
    return PD_OK;
}

double pd_impact_expected_penetration_radii(const pd_impact_input *in)
{
    /* fit to the ALE crater depths of Cu 30 um on the PA6 set (0.82 / 1.25 / 1.71 R at 200 / 300 / 400 m/s) */
    return 4.4e-5 * in->velocity_m_s * sqrt(in->particle_density_kg_m3);
}

double pd_impact_default_depth_radii(const pd_impact_input *in)
{
    if (in->method == PD_METHOD_EROSION) return 5.0;
    return fmax(5.0, 3.0 + pd_impact_expected_penetration_radii(in));
}

pd_status pd_impact_run(const pd_impact_input *in, pd_impact_result *out, pd_error *err)
{
    memset(out, 0, sizeof *out);
    pd_status rc = validate(in, err);
    if (rc) return rc;
    double t_start = now_s();
    const double R = 0.5 * in->particle_diameter_m, V = in->velocity_m_s;
    pd_mesh_spec spec;
    pd_mesh mesh = {0};
    pd_fe *fe = NULL;
    size_t hist_cap = 0;
    const double depth_radii = in->depth_radii > 0 ? in->depth_radii : pd_impact_default_depth_radii(in);
    out->depth_radii = depth_radii;
    out->method = in->method;
    rc = pd_mesh_spec_for_level(in->mesh, R, in->width_radii, depth_radii, &spec, err);
    if (rc) return rc;
    if (in->mesh_h_radii > 0) spec.h_fine_m = in->mesh_h_radii * R;
    if (in->mesh_fine_radii > 0) spec.fine_width_m = spec.fine_depth_m = in->mesh_fine_radii * R;
    rc = pd_mesh_graded(&spec, &mesh, err);
    if (rc) return rc;
    pd_fe_material mat = {0};
    mat.law = in->tnm ? PD_FE_TNM : PD_FE_NEO_HOOKE;
    mat.density_kg_m3 = in->substrate_density_kg_m3;
    mat.youngs_pa = in->elastic_youngs_pa;
    mat.poisson = in->elastic_poisson;
    mat.tnm = in->tnm;
    mat.failure_strain = in->failure_strain;
    pd_fe_controls ctl_ale;
    const pd_fe_controls *ctl = in->fe_controls;
    if (!ctl && in->method == PD_METHOD_ALE) {
        /* without deletion the viscous form alone lets the crowded elements under the sphere zig-zag (hourglass
         * modes cross neighbouring rows at 400 m/s); the FB stiffness form holds them (docs/impact.md section 3) */
        pd_fe_controls_defaults(&ctl_ale);
        ctl_ale.hourglass_stiffness = 0.05;
        ctl = &ctl_ale;
    }
    rc = pd_fe_create(&mesh, &mat, ctl, &fe, err);
    if (rc) goto done;
    if (in->method == PD_METHOD_ALE) {
        pd_ale_controls ac;
        if (in->ale) {
            ac = *in->ale;
        } else {
            pd_ale_controls_defaults(&ac);
            ac.zone_r_m = 4 * R;
            ac.zone_depth_m = fmin(depth_radii, 4 + pd_impact_expected_penetration_radii(in)) * R;
        }
        rc = pd_fe_set_ale(fe, &ac, err);
        if (rc) goto done;
    }
    out->nodes = (long)mesh.n_nodes;
    out->elements = (long)mesh.n_elems;
    out->h_contact_m = mesh.h_contact_m;

    /* docs/impact.md: per radian, the sphere carries M / (2 pi); it starts just touching the surface */
    const double M = 4.0 / 3.0 * PD_PI * R * R * R * in->particle_density_kg_m3;
    pd_sphere sph = {R, R, -V, M / (2 * PD_PI)};
    const double ke0 = 0.5 * M * V * V, t_dv = in->particle_diameter_m / V;
    const double t_limit = in->time_limit_d_over_v * t_dv;
    const double t_rest = 0.5 * t_dv, v_rest = 0.02 * V;
    const double t_hist = t_limit / 2000;
    const double z_bottom = -depth_radii * R;
    double first_contact = -1, last_contact = -1, rest_since = -1, next_hist = 0, dt_min = INFINITY, dt_first = 0;
    double drift = 0;
    /* running mean of the contact force over a few steps: the kinematic contact force is spiky */
    enum { NAVG = 8 };
    double fbuf[NAVG] = {0}, fsum = 0;
    pd_impact_energy e;
    pd_impact_end end = PD_END_TIME_LIMIT;
    long step = 0, last_contact_step = 0;
    for (;;) {
        pd_fe_step_info info;
        rc = pd_fe_step(fe, &sph, in->friction, &info, err);
        if (rc) goto done;
        step++;
        double t = info.t_s;
        if (info.dt_s < dt_min) dt_min = info.dt_s;
        if (step == 1) dt_first = info.dt_s;
        /* collapsing elements drive the stable step to zero and the run would never end */
        if (info.dt_s < 1e-2 * dt_first) {
            if (in->method == PD_METHOD_ALE)
                rc = pd_fail(err, PD_ENUMERIC,
                             "impact: the ALE mesh failed at t = %.3g s, %.2f R deep: the stable step fell to %.3g s "
                             "(1/100 of the initial %.3g s); a fixed-topology mesh cannot follow this impact, so "
                             "there is no answer (try a finer mesh, or --method erosion)",
                             t, (R - sph.z_m) / R, info.dt_s, dt_first);
            else
                rc = pd_fail(err, PD_ENUMERIC,
                             "impact: the stable time step fell to %.3g s (1/100 of the initial %.3g s) at t = %.3g s: "
                             "elements are collapsing; use element deletion (failure strain > 0) or another mesh",
                             info.dt_s, dt_first, t);
            goto done;
        }
        fsum += info.sphere_force_n - fbuf[step % NAVG];
        fbuf[step % NAVG] = info.sphere_force_n;
        if (fsum / NAVG > out->max_contact_force_n) out->max_contact_force_n = fsum / NAVG;
        if (info.contact_nodes) {
            if (first_contact < 0) first_contact = t - info.dt_s;
            last_contact = t;
            last_contact_step = step;
            if (info.max_contact_radius_m > out->crater_radius_m) out->crater_radius_m = info.max_contact_radius_m;
        }
        double pen = R - sph.z_m;
        if (pen > out->max_penetration_m) out->max_penetration_m = pen;
        /* honest ends: the block's bottom is a wall for the sphere; within one radius of it the answer would
         * be the block's, not the substrate's */
        if (sph.z_m - R <= z_bottom + R) {
            end = PD_END_PERFORATED;
            break;
        }
        int sample = (step % 8) == 0;
        int hist = in->keep_history && t >= next_hist;
        if (sample || hist) {
            pd_fe_energy(fe, &sph, &e);
            double d = fabs(e.total_j - ke0) / ke0;
            if (d > drift) drift = d;
            rc = energy_guard(&e, ke0, t, err);
            if (rc) goto done;
            if (hist) {
                rc = push_history(out, &hist_cap, &e, err);
                if (rc) goto done;
                next_hist += t_hist;
            }
        }
        /* termination, impact.h: separated and moving away / at rest embedded / time limit */
        /* separated: moving away and out of contact for a quarter of the contact duration (>= 50 steps) */
        if (first_contact >= 0 && !info.contact_nodes && sph.v_m_s > 0 &&
            t - last_contact >= 0.15 * (last_contact - first_contact) && step - last_contact_step >= 50) {
            end = PD_END_SEPARATED;
            break;
        }
        if (first_contact >= 0 && info.contact_nodes && fabs(sph.v_m_s) < v_rest) {
            if (rest_since < 0) rest_since = t;
            if (t - rest_since >= t_rest) {
                end = PD_END_EMBEDDED;
                break;
            }
        } else {
            rest_since = -1;
        }
        if (t >= t_limit) {
            end = PD_END_TIME_LIMIT;
            break;
        }
        if (in->progress && step % 200 == 0 && in->progress(in->progress_ctx, t / t_limit)) {
            rc = pd_fail(err, PD_ECANCELED, "impact: cancelled at t = %g s (%.0f%% of the time limit)", t,
                         100 * t / t_limit);
            goto done;
        }
    }
    pd_fe_energy(fe, &sph, &e);
    {
        double d = fabs(e.total_j - ke0) / ke0;
        if (d > drift) drift = d;
        rc = energy_guard(&e, ke0, pd_fe_time_s(fe), err);
        if (rc) goto done;
    }
    /* at the time limit: at rest (kinetic energy below 1 % of KE0) is embedded; still moving in is unfinished;
     * moving out while in contact gives eta from v_z, an upper bound (the contact can only push it further) */
    if (end == PD_END_TIME_LIMIT) {
        if (fabs(sph.v_m_s) < 0.1 * V)
            end = PD_END_EMBEDDED;
        else if (sph.v_m_s < 0)
            end = PD_END_UNFINISHED;
    }
    if (in->keep_history) {
        rc = push_history(out, &hist_cap, &e, err);
        if (!rc) rc = keep_crater(fe, &mesh, out, err);
        if (rc) goto done;
    }
    out->end = end;
    out->final_velocity_m_s = sph.v_m_s;
    out->rebound_velocity_m_s = (end == PD_END_EMBEDDED || sph.v_m_s <= 0) ? 0 : sph.v_m_s;
    /* seed paper Eq. 4; no eta where the run says nothing about the substrate */
    out->eta = (V * V - out->rebound_velocity_m_s * out->rebound_velocity_m_s) / (V * V);
    if (end == PD_END_PERFORATED || end == PD_END_UNFINISHED) out->eta = NAN;
    out->remaps = pd_fe_remaps(fe);
    out->remap_over_ke0 = e.remap_j / ke0;
    out->contact_time_s = first_contact >= 0 ? last_contact - first_contact : 0;
    out->steps = step;
    size_t distorted = 0;
    out->eroded_elements = (long)pd_fe_eroded(fe, &distorted, &out->eroded_volume_m3);
    out->distorted_elements = (long)distorted;
    out->energy_final = e;
    out->energy_drift_frac = drift;
    double internal = e.strain_j + e.plastic_j + e.artificial_j;
    out->artificial_over_internal = internal > 0 ? e.artificial_j / internal : 0;
    out->dt_min_s = dt_min;
    if (in->progress) (void)in->progress(in->progress_ctx, 1.0);
done:
    pd_fe_destroy(fe);
    pd_mesh_free(&mesh);
    out->wall_time_s = now_s() - t_start;
    if (rc) pd_impact_result_free(out);
    return rc;
}
