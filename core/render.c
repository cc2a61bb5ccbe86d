/* render.c — the prediction documents (render.h): a point's and a powder's, from one plan. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "answer_interval.h"
#include "jsonutil.h"
#include "polydep/coverage.h"
#include "render.h"
#include "solve.h"
#include "warnings.h"

void pd_render_no_eta_warning(cJSON *warnings, const pd_substrate *sub, const pd_cache_key *k, const pd_cache_result *r)
{
    char text[600];
    pd_impact_method m = PD_METHOD_ALE;
    pd_error err;
    if (pd_solve_version_method(k->solver_version, &m, &err)) m = PD_METHOD_ALE;
    double depth = pd_solve_depth_radii(sub, k), d_m = pd_cache_key_diameter_m(k);
    double pen_radii = r->max_penetration_m / (0.5 * d_m);
    int perforated = strcmp(r->end_reason, "perforated") == 0;
    /* docs/impact.md section 5: the block's bottom is a contact surface, so a run that reaches it (or is still
     * going down at the time limit) answers for the block, not for the substrate */
    snprintf(text, sizeof text,
             "no eta: the run ended %s (%s, %.1f particle radii deep in a block %.1f radii deep, the depth the "
             "service uses for this point): it says nothing about deposition, so the verdict is invalid. The point "
             "is outside what the service can answer (its block depth is automatic); polydep impact --method %s "
             "--depth-radii %.0f%s runs it on a block twice as deep",
             r->end_reason,
             perforated ? "the particle came within one radius of the block's bottom"
                        : "the particle was still moving into the substrate at the time limit",
             pen_radii, depth, pd_impact_method_str(m), ceil(2 * (isnan(depth) ? 5 : depth)),
             perforated ? "" : " --time-limit 16");
    pd_warnings_add_text(warnings, text);
}

cJSON *pd_render_model(const pd_substrate *sub, const char *solver_version, const char *mesh)
{
    cJSON *model = cJSON_CreateObject();
    pd_impact_method m = PD_METHOD_ALE;
    pd_error err;
    int known = pd_solve_version_method(solver_version, &m, &err) == PD_OK;
    cJSON_AddStringToObject(model, "solver_version", solver_version);
    if (known) cJSON_AddStringToObject(model, "method", pd_impact_method_str(m));
    cJSON_AddStringToObject(model, "material_set", sub->id);
    cJSON_AddStringToObject(model, "material_set_version", sub->version);
    double fs = pd_solve_failure_strain(sub, m), damage = pd_solve_version_damage_strain(solver_version);
    if (known && fs > 0)
        cJSON_AddNumberToObject(model, "failure_strain", fs);
    else
        cJSON_AddNullToObject(model, "failure_strain");
    if (damage > 0) cJSON_AddNumberToObject(model, "damage_strain", damage); /* ALE's regularised damage */
    cJSON_AddNumberToObject(model, "friction", pd_solve_friction());
    cJSON_AddStringToObject(model, "mesh", mesh);
    cJSON_AddStringToObject(model, "coverage_model", "include/polydep/coverage.h, Table 4 fit");
    return model;
}

cJSON *pd_render_point(pd_cache *c, const pd_query *q, const pd_substrate *sub, const pd_cache_key *k,
                       const pd_cache_result *r, pd_source source, const pd_interp *ip)
{
    cJSON *j = cJSON_CreateObject();
    if (!j) return NULL;
    double eta = r->eta;
    int has_eta = pd_cache_result_has_eta(r); /* 0: perforated or unfinished, verdict "invalid" */
    double rho = pd_cache_key_density_kg_m3(k), d = pd_cache_key_diameter_m(k);
    double v = (double)k->velocity_m_s;
    cJSON *warnings = cJSON_CreateArray();
    if (sub->trust_warning[0]) pd_warnings_add_text(warnings, sub->trust_warning);
    if (!has_eta) pd_render_no_eta_warning(warnings, sub, k, r);

    /* Deposition probability and coverage: include/polydep/coverage.h (branch coating), the paper's
     * Table 4 calibration, one particle size. */
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = sub->eta_threshold;
    /* the interval widens the probability's width (answer_interval.h; unchanged without a part) */
    pd_answer_parts cached;
    pd_error perr = {{0}};
    /* an exact result: the finer mesh's and the ensemble members' results, when cached */
    if (!ip && (!c || pd_answer_parts_lookup(c, k, &cached, &perr))) {
        memset(&cached, 0, sizeof cached);
        cached.unread = 1;
    }
    cJSON *ivj = cJSON_CreateObject();
    if (!ivj || (has_eta && pd_answer_add_interval(ivj, eta, sub->eta_threshold, ip ? ip->error_estimate : -1.0,
                                                   ip ? NULL : &cached, &cm))) {
        cJSON_Delete(ivj);
        cJSON_Delete(j);
        cJSON_Delete(warnings);
        return NULL;
    }
    double p_dep = has_eta ? pd_coverage_probability(&cm, eta) : 0;
    double mass_kg_m2 = 0;
    pd_error err;
    if (q->powder_mass_g_m2 > 0) {
        mass_kg_m2 = 1e-3 * q->powder_mass_g_m2;
    } else {
        pd_spray spray;
        pd_spray_default(&spray);
        if (pd_spray_mass_per_area(&spray, &mass_kg_m2, &err)) mass_kg_m2 = 0;
    }
    pd_psd_node node = {d, d, d, 1, 1, 1};
    pd_coverage_input cin = {rho, d, &node, 1, &p_dep, &v, mass_kg_m2};
    pd_coverage_result cov;
    int have_cov = has_eta && pd_coverage_predict(&cm, &cin, &cov, &err) == PD_OK;

    pd_json_add(j, "eta", has_eta ? cJSON_CreateNumber(eta) : cJSON_CreateNull());
    cJSON_AddStringToObject(j, "verdict", !has_eta ? "invalid" : eta > sub->eta_threshold ? "deposit" : "rebound");
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    pd_json_move_members(j, ivj);
    pd_json_add(j, "deposition_probability", has_eta ? cJSON_CreateNumber(p_dep) : cJSON_CreateNull());
    if (have_cov)
        cJSON_AddNumberToObject(j, "coverage_pct", 100 * cov.coverage);
    else
        cJSON_AddNullToObject(j, "coverage_pct");
    cJSON_AddNumberToObject(j, "rebound_velocity_m_s", r->rebound_velocity_m_s);
    cJSON_AddStringToObject(j, "source", pd_source_str(source));
    if (!ip) { /* a solved result: its stored history is at /v1/results/{result_id}/history */
        char rid[PD_CACHE_RESULT_ID_LEN];
        pd_cache_result_id(k, rid);
        cJSON_AddStringToObject(j, "result_id", rid);
    }

    cJSON *in = cJSON_AddObjectToObject(j, "inputs");
    cJSON_AddStringToObject(in, "substrate", sub->id);
    cJSON *part = cJSON_AddObjectToObject(in, "particle");
    if (q->particle[0]) cJSON_AddStringToObject(part, "material", q->particle);
    cJSON_AddNumberToObject(part, "density_g_cm3", 1e-3 * rho);
    cJSON_AddNumberToObject(in, "diameter_um", 1e6 * d);
    cJSON_AddNumberToObject(in, "velocity_m_s", v);
    cJSON_AddNumberToObject(in, "powder_mass_g_m2", 1e3 * mass_kg_m2);
    char key[PD_CACHE_KEY_MAX];
    pd_cache_key_str(k, key, sizeof key);
    cJSON_AddStringToObject(in, "cache_key", key);

    pd_json_add(j, "model", pd_render_model(sub, k->solver_version, k->mesh));

    if (ip) {
        cJSON *ij = cJSON_AddObjectToObject(j, "interpolation");
        cJSON_AddStringToObject(ij, "method", "trilinear in velocity, density, diameter");
        cJSON_AddNumberToObject(ij, "corners", ip->corners);
        cJSON_AddNumberToObject(ij, "error_estimate", ip->error_estimate);
        cJSON *box = cJSON_AddObjectToObject(ij, "cell");
        cJSON_AddNumberToObject(box, "velocity_lo_m_s", (double)ip->box.velocity_lo);
        cJSON_AddNumberToObject(box, "velocity_hi_m_s", (double)ip->box.velocity_hi);
        cJSON_AddNumberToObject(box, "density_lo_g_cm3", 1e-3 * (double)ip->box.density_lo);
        cJSON_AddNumberToObject(box, "density_hi_g_cm3", 1e-3 * (double)ip->box.density_hi);
        cJSON_AddNumberToObject(box, "diameter_lo_um", 1e-3 * (double)ip->box.diameter_lo);
        cJSON_AddNumberToObject(box, "diameter_hi_um", 1e-3 * (double)ip->box.diameter_hi);
        if (fabs(eta - sub->eta_threshold) < ip->error_estimate) pd_warnings_add(warnings, PD_WARN_VERDICT_UNCERTAIN);
    }
    pd_warnings_add_map_range(warnings, 1e-3 * rho, 1e6 * d, 1e6 * d, v, v, 0);
    if (r->energy_drift_frac > 0.05) pd_warnings_add(warnings, PD_WARN_ENERGY_DRIFT);
    if (strcmp(r->end_reason, "time_limit") == 0) pd_warnings_add(warnings, PD_WARN_TIME_LIMIT);
    if (have_cov) pd_warnings_add_bits(warnings, "coverage", cov.warnings, PD_COV_WARN_COUNT, pd_coverage_warning_str);
    pd_json_add(j, "warnings", warnings);

    cJSON *det = cJSON_AddObjectToObject(j, "details");
    cJSON_AddStringToObject(det, "end", r->end_reason);
    cJSON_AddNumberToObject(det, "max_penetration_m", r->max_penetration_m);
    cJSON_AddNumberToObject(det, "crater_radius_m", r->crater_radius_m);
    cJSON_AddNumberToObject(det, "eroded_volume_m3", r->eroded_volume_m3);
    cJSON_AddNumberToObject(det, "contact_time_s", r->contact_time_s);
    if (!ip) {
        cJSON_AddNumberToObject(det, "energy_drift_frac", r->energy_drift_frac);
        cJSON_AddNumberToObject(det, "artificial_over_internal", r->artificial_over_internal);
        cJSON *energy = cJSON_Parse(r->energy_json ? r->energy_json : "{}");
        pd_json_add(det, "energy_j", energy ? energy : cJSON_CreateObject());
        cJSON_AddNumberToObject(det, "wall_time_s", r->wall_time_s);
        cJSON_AddNumberToObject(det, "steps", (double)r->steps);
    }
    return j;
}

static const char *psd_warning_str(unsigned bit)
{
    return bit == PD_PSD_WARN_NOT_LOGNORMAL ? "the quantiles misfit a log-normal by more than 10 %"
                                            : "geometric standard deviation above 3: a very wide powder";
}

/* eta at the D50: the middle node for odd n, else linear in ln d between the nodes around it. */
static double eta_at(const pd_plan *pl, double d_m)
{
    if (pl->n == 1 || d_m <= pl->nodes[0].diameter_m) return pl->eta[0];
    for (size_t i = 1; i < pl->n; i++)
        if (d_m <= pl->nodes[i].diameter_m) {
            double t =
                log(d_m / pl->nodes[i - 1].diameter_m) / log(pl->nodes[i].diameter_m / pl->nodes[i - 1].diameter_m);
            return (1 - t) * pl->eta[i - 1] + t * pl->eta[i];
        }
    return pl->eta[pl->n - 1];
}

/* One size slice of a powder's "distribution.sizes" (p_i its deposition probability), with the warnings of a
 * slice outside the solver's sizes or below its velocities. */
static cJSON *render_slice(const pd_plan *pl, size_t i, double p_i, cJSON *warnings)
{
    const pd_substrate *sub = pl->sub;
    cJSON *s = cJSON_CreateObject();
    const pd_psd_node *nd = &pl->nodes[i];
    cJSON_AddNumberToObject(s, "diameter_um", 1e6 * nd->diameter_m);
    cJSON_AddNumberToObject(s, "d_lo_um", 1e6 * nd->d_lo_m);
    if (isfinite(nd->d_hi_m))
        cJSON_AddNumberToObject(s, "d_hi_um", 1e6 * nd->d_hi_m);
    else
        cJSON_AddNullToObject(s, "d_hi_um");
    cJSON_AddNumberToObject(s, "mass_fraction", nd->mass_fraction);
    cJSON_AddNumberToObject(s, "number_fraction", nd->number_fraction);
    cJSON_AddNumberToObject(s, "area_fraction", nd->area_fraction);
    cJSON_AddNumberToObject(s, "velocity_m_s", pl->v_m_s[i]);
    int slice_eta = !isnan(pl->eta[i]);
    pd_json_add(s, "eta", slice_eta ? cJSON_CreateNumber(pl->eta[i]) : cJSON_CreateNull());
    pd_json_add(s, "deposition_probability", slice_eta ? cJSON_CreateNumber(p_i) : cJSON_CreateNull());
    cJSON_AddStringToObject(s, "verdict",
                            !slice_eta                        ? "invalid"
                            : pl->eta[i] > sub->eta_threshold ? "deposit"
                                                              : "rebound");
    cJSON_AddStringToObject(s, "source", pd_source_str(pl->source[i]));
    if (pl->solvable[i]) {
        char key[PD_CACHE_KEY_MAX];
        pd_cache_key_str(&pl->key[i], key, sizeof key);
        cJSON_AddStringToObject(s, "cache_key", key);
    }
    if (pl->d_key_m[i] != nd->diameter_m) {
        char t[200];
        snprintf(t, sizeof t, "the %.3g um size slice is outside the solver's 1-200 um: its eta is taken at %g um",
                 1e6 * nd->diameter_m, 1e6 * pl->d_key_m[i]);
        pd_warnings_add_text(warnings, t);
    }
    if (!pl->solvable[i]) {
        char t[200];
        snprintf(t, sizeof t,
                 "the %.3g um size slice impacts at %.0f m/s, below the solver's 50 m/s: taken as "
                 "not depositing (eta 0)",
                 1e6 * nd->diameter_m, pl->v_m_s[i]);
        pd_warnings_add_text(warnings, t);
    }
    return s;
}

static cJSON *render_powder(const pd_plan *pl)
{
    const pd_substrate *sub = pl->sub;
    const pd_powder_query *pq = &pl->pq;
    pd_error err;
    cJSON *j = cJSON_CreateObject(), *warnings = cJSON_CreateArray();
    if (sub->trust_warning[0]) pd_warnings_add_text(warnings, sub->trust_warning);
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = sub->eta_threshold;
    double p[PD_POWDER_NODES_MAX];
    size_t no_eta = 0; /* slices whose run ended perforated or unfinished: no eta, counted as not depositing */
    for (size_t i = 0; i < pl->n; i++) {
        no_eta += isnan(pl->eta[i]);
        p[i] = isnan(pl->eta[i]) ? 0 : pd_coverage_probability(&cm, pl->eta[i]);
    }
    pd_psd_deposit dep;
    memset(&dep, 0, sizeof dep);
    pd_psd_integrate(pl->nodes, pl->n, p, &dep, &err);

    /* the dose: spray, powder_mass_g_m2, or the paper's default spray */
    pd_spray sp;
    pd_spray_default(&sp);
    sp.feed_rate_kg_s = pq->feed_g_min / 60e3;
    sp.traverse_m_s = 1e-3 * pq->traverse_mm_s;
    sp.spot_width_m = 1e-3 * pq->spot_width_mm;
    sp.passes = pq->passes;
    double m_a = 0;
    if (pq->q.powder_mass_g_m2 > 0)
        m_a = 1e-3 * pq->q.powder_mass_g_m2;
    else if (pd_spray_mass_per_area(&sp, &m_a, &err))
        m_a = 0;
    double d32 = pq->size == PD_POWDER_ONE_SIZE ? pl->nodes[0].diameter_m : pd_psd_sauter_m(&pl->psd);
    pd_coverage_input ci = {pl->rho_kg_m3, d32, pl->nodes, pl->n, p, pl->v_m_s, m_a};
    pd_coverage_result cr;
    int have_cov = pd_coverage_predict(&cm, &ci, &cr, &err) == PD_OK;
    char why_no_cov[300] = "";
    if (!have_cov) snprintf(why_no_cov, sizeof why_no_cov, "coverage not computed: %s", err.msg);

    double eta50 = eta_at(pl, pl->d50_m), v50 = pl->v_d50_m_s;
    pd_json_add(j, "eta", isnan(eta50) ? cJSON_CreateNull() : cJSON_CreateNumber(eta50));
    /* a powder with a slice of unknown eta has no honest verdict (docs/service.md) */
    cJSON_AddStringToObject(j, "verdict", no_eta ? "invalid" : eta50 > sub->eta_threshold ? "deposit" : "rebound");
    cJSON_AddNumberToObject(j, "eta_threshold", sub->eta_threshold);
    pd_json_add(j, "deposition_probability",
                isnan(eta50) ? cJSON_CreateNull() : cJSON_CreateNumber(pd_coverage_probability(&cm, eta50)));
    if (no_eta) {
        char t[300];
        snprintf(t, sizeof t,
                 "%zu of %zu size slices have no eta (their runs ended perforated or unfinished: outside what the "
                 "model answers on its block, see their cache_key with POST /v1/predict): the verdict is invalid, "
                 "and the fractions deposited and the coverage count those slices as not depositing",
                 no_eta, pl->n);
        pd_warnings_add_text(warnings, t);
    }
    if (have_cov)
        cJSON_AddNumberToObject(j, "coverage_pct", 100 * cr.coverage);
    else
        cJSON_AddNullToObject(j, "coverage_pct");
    cJSON_AddNumberToObject(j, "rebound_velocity_m_s", isnan(eta50) ? 0 : v50 * sqrt(fmax(0, 1 - eta50)));
    cJSON_AddNumberToObject(j, "velocity_m_s", v50);
    int solved = 0, interp = 0, cached = 0;
    for (size_t i = 0; i < pl->n; i++) {
        solved += pl->source[i] == PD_SOURCE_SOLVER;
        interp += pl->source[i] == PD_SOURCE_INTERPOLATED;
        cached += pl->source[i] == PD_SOURCE_CACHE;
    }
    cJSON_AddStringToObject(j, "source", pd_source_str(pd_plan_source(pl)));

    cJSON *dist = cJSON_AddObjectToObject(j, "distribution");
    cJSON_AddStringToObject(dist, "basis", "by mass (log-normal), n equal-mass slices, each at its mass median");
    cJSON_AddNumberToObject(dist, "nodes", (double)pl->n);
    cJSON_AddNumberToObject(dist, "mass_median_um", 1e6 * pl->d50_m);
    cJSON_AddNumberToObject(dist, "gsd", exp(pl->psd.sigma_ln));
    cJSON_AddNumberToObject(dist, "sauter_um", 1e6 * d32);
    cJSON_AddNumberToObject(dist, "number_median_um", 1e6 * pd_psd_number_median_m(&pl->psd));
    if (pq->size == PD_POWDER_QUANTILES || pq->size == PD_POWDER_PAPER) {
        cJSON_AddNumberToObject(dist, "fit_max_rel_misfit", pl->fit.max_rel_misfit);
        cJSON_AddNumberToObject(dist, "fitted_d10_um", 1e6 * pd_psd_quantile_m(&pl->psd, 0.1));
        cJSON_AddNumberToObject(dist, "fitted_d90_um", 1e6 * pd_psd_quantile_m(&pl->psd, 0.9));
    }
    cJSON_AddNumberToObject(dist, "mass_fraction_deposited", dep.mass_fraction);
    cJSON_AddNumberToObject(dist, "number_fraction_deposited", dep.number_fraction);
    cJSON_AddNumberToObject(dist, "area_fraction_deposited", dep.area_fraction);
    if (dep.deposit_d_max_m > 0) {
        cJSON_AddNumberToObject(dist, "deposit_d_min_um", 1e6 * dep.deposit_d_min_m);
        cJSON_AddNumberToObject(dist, "deposit_d_max_um", 1e6 * dep.deposit_d_max_m);
    } else {
        cJSON_AddNullToObject(dist, "deposit_d_min_um");
        cJSON_AddNullToObject(dist, "deposit_d_max_um");
    }
    cJSON *sizes = cJSON_AddArrayToObject(dist, "sizes");
    double d_lo = INFINITY, d_hi = 0, v_lo = INFINITY, v_hi = 0, err_max = 0;
    for (size_t i = 0; i < pl->n; i++) {
        const pd_psd_node *nd = &pl->nodes[i];
        pd_json_add(sizes, NULL, render_slice(pl, i, p[i], warnings));
        d_lo = fmin(d_lo, nd->diameter_m), d_hi = fmax(d_hi, nd->diameter_m);
        if (pl->solvable[i]) v_lo = fmin(v_lo, pl->v_m_s[i]), v_hi = fmax(v_hi, pl->v_m_s[i]);
        err_max = fmax(err_max, pl->eta_err[i]);
    }

    if (pq->q.has_process) {
        cJSON *pr = cJSON_AddObjectToObject(j, "process");
        pd_query_process_json(pr, pq);
        cJSON_AddNumberToObject(pr, "mass_flow_g_s", 1e3 * pl->noz_d50.mass_flow_kg_s);
        cJSON_AddNumberToObject(pr, "exit_mach", pl->noz_d50.exit_mach);
        cJSON_AddNumberToObject(pr, "jet_velocity_m_s", pl->noz_d50.jet_velocity_m_s);
        cJSON_AddNumberToObject(pr, "velocity_m_s", v50);
        cJSON_AddNumberToObject(pr, "velocity_d50_m_s", v50);
        cJSON_AddNumberToObject(pr, "particle_exit_velocity_d50_m_s", pl->noz_d50.particle_exit_velocity_m_s);
    }
    cJSON *spj = cJSON_AddObjectToObject(j, "spray");
    if (pq->q.powder_mass_g_m2 > 0) {
        cJSON_AddStringToObject(spj, "dose_from", "powder_mass_g_m2");
    } else {
        cJSON_AddStringToObject(spj, "dose_from", pq->q.has_spray ? "spray" : "default (the paper's experiment)");
        cJSON_AddNumberToObject(spj, "feed_g_min", pq->feed_g_min);
        cJSON_AddNumberToObject(spj, "traverse_mm_s", pq->traverse_mm_s);
        cJSON_AddNumberToObject(spj, "spot_width_mm", pq->spot_width_mm);
        cJSON_AddNumberToObject(spj, "passes", pq->passes);
    }
    cJSON_AddNumberToObject(spj, "powder_mass_g_m2", 1e3 * m_a);
    if (have_cov) {
        cJSON_AddNumberToObject(spj, "saturation_coverage_pct", 100 * cr.saturation_coverage);
        cJSON_AddNumberToObject(spj, "saturation_mass_g_m2", 1e3 * cr.saturation_mass_kg_m2);
        cJSON_AddNumberToObject(spj, "projected_area_ratio", cr.projected_area_ratio);
    }

    cJSON *in = cJSON_AddObjectToObject(j, "inputs");
    cJSON_AddStringToObject(in, "substrate", sub->id);
    cJSON *part = cJSON_AddObjectToObject(in, "particle");
    if (pq->q.particle[0]) cJSON_AddStringToObject(part, "material", pq->q.particle);
    cJSON_AddNumberToObject(part, "density_g_cm3", pq->q.density_g_cm3);
    if (pq->size == PD_POWDER_ONE_SIZE) {
        cJSON_AddNumberToObject(in, "diameter_um", pq->q.diameter_um);
    } else {
        cJSON *ps = cJSON_AddObjectToObject(in, "psd");
        if (pq->size == PD_POWDER_PAPER) cJSON_AddStringToObject(ps, "powder", pq->powder);
        if (pq->size == PD_POWDER_QUANTILES) cJSON_AddNumberToObject(ps, "d10_um", pq->d10_um);
        cJSON_AddNumberToObject(ps, "d50_um", pq->size == PD_POWDER_PAPER ? 1e6 * pl->d50_m : pq->d50_um);
        if (pq->size == PD_POWDER_QUANTILES) cJSON_AddNumberToObject(ps, "d90_um", pq->d90_um);
        if (pq->size == PD_POWDER_GSD) cJSON_AddNumberToObject(ps, "gsd", pq->gsd);
        cJSON_AddNumberToObject(ps, "nodes", (double)pl->n);
    }
    if (!pq->q.has_process) cJSON_AddNumberToObject(in, "velocity_m_s", pq->q.velocity_m_s);
    cJSON_AddStringToObject(in, "mode", pd_mode_str(pq->q.mode));

    cJSON *model = pd_render_model(sub, pd_plan_solver_version(pl), pl->env.mesh); /* the keys' (damage too) */
    cJSON_AddStringToObject(model, "velocity_model",
                            pq->q.has_process ? "include/polydep/nozzle.h (quasi-1-D isentropic, Henderson drag)"
                                              : "given velocity_m_s, the same for every size");
    pd_json_add(j, "model", model); /* last: a failed add deletes model */

    /* everything outside a validated range says so */
    if (pl->fit.warnings) pd_warnings_add_bits(warnings, "powder", pl->fit.warnings, 2, psd_warning_str);
    if (pq->size == PD_POWDER_GSD && pq->gsd > 3) pd_warnings_add(warnings, PD_WARN_PSD_WIDE);
    if (pl->paper_rho_kg_m3 > 0 && fabs(pl->paper_rho_kg_m3 - pl->rho_kg_m3) > 0.01 * pl->paper_rho_kg_m3)
        pd_warnings_add(warnings, PD_WARN_PSD_OTHER_METAL);
    pd_warnings_add_bits(warnings, "nozzle", pl->noz_warn, PD_NOZ_WARN_COUNT, pd_nozzle_warning_str);
    if (have_cov)
        pd_warnings_add_bits(warnings, "coverage", cr.warnings, PD_COV_WARN_COUNT, pd_coverage_warning_str);
    else
        pd_warnings_add_text(warnings, why_no_cov);
    pd_warnings_add_map_range(warnings, pq->q.density_g_cm3, 1e6 * d_lo, 1e6 * d_hi, v_lo, v_hi, 1);
    if (interp && fabs(eta50 - sub->eta_threshold) < err_max) pd_warnings_add(warnings, PD_WARN_VERDICT_UNCERTAIN);
    if (pl->n > 1 && pl->n < 9) pd_warnings_add(warnings, PD_WARN_FEW_NODES);
    cJSON_AddItemToObject(j, "warnings", warnings);

    cJSON *det = cJSON_AddObjectToObject(j, "details");
    cJSON_AddNumberToObject(det, "points", (double)pl->n);
    cJSON_AddNumberToObject(det, "from_cache", cached);
    cJSON_AddNumberToObject(det, "interpolated", interp);
    cJSON_AddNumberToObject(det, "solved", solved);
    cJSON_AddNumberToObject(det, "not_impacting", (double)(pl->n - (size_t)(cached + interp + solved)));
    cJSON_AddNumberToObject(det, "max_interpolation_error", err_max);
    return j;
}

cJSON *pd_render_prediction(pd_cache *c, const pd_plan *pl)
{
    if (pl->kind == PD_PLAN_POWDER) return render_powder(pl);
    pd_source source = pl->source[0];
    return pd_render_point(c, &pl->pq.q, pl->sub, &pl->key[0], &pl->result, source,
                           source == PD_SOURCE_INTERPOLATED ? &pl->interp : NULL);
}
