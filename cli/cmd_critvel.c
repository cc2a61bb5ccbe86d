/* cmd_critvel.c — `polydep critical-velocity`: the impact velocity at which eta first reaches the
 * substrate's threshold, by direct solves (critvel.h), for one diameter or, over a list of diameters,
 * the window of deposition with its upper limit (crater deeper than the particle diameter); optionally
 * its interval (cli_solve.h), a check by solves at v_cr +- 10 m/s, and the lowest inlet pressure that
 * reaches it through the nozzle model; for a powder (--powder, --psd, --d50 with --gsd) the velocities at which
 * given shares of its mass deposit (pd_critvel_powder, written as the daemon writes them: critvel_doc.h).
 * Units at this edge: g/cm3, um, m/s, MPa; SI inside.
 * docs/critical-velocity.md. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli_args.h"
#include "cli_solve.h"
#include "commands.h"
#include "critvel_doc.h"
#include "jsonutil.h"
#include "polydep/critvel.h"

#define MAX_DIAMETERS 16
/* the velocities at which the seed paper sprayed and measured (its Table 4) */
#define VALIDATED_LO_M_S 200.0
#define VALIDATED_HI_M_S 400.0

static const char synopsis[] =
    "usage: polydep critical-velocity (--density G_CM3 | --material Cu) (--diameter UM | --diameters LIST)\n"
    "                                 [options]\n"
    "       polydep critical-velocity (--density G_CM3 | --material Cu) (--powder Sn|Cu | --psd D10,D50,D90 |\n"
    "                                 --d50 UM --gsd G) [--nodes N] [--mass-fractions Q,Q...] [options]\n"
    "  The lowest impact velocity at which eta reaches the substrate's threshold (0.8 for PA6), by\n"
    "  sampling upward and Brent's method over direct solves; with --diameters the window of deposition;\n"
    "  with a powder the velocities at which shares of its mass deposit (each of --nodes size slices\n"
    "  searched; docs/critical-velocity.md sec. 5).\n";

static const char *const format_names[] = {"json", "csv", NULL};

typedef struct point_ctx {
    const pd_material_set *mat;
    pd_mesh_level mesh;
    double density_kg_m3, diameter_m;
    int depth; /* 0: response eta; 1: response max penetration / diameter */
} point_ctx;

static pd_status response(void *ctx, double v, double *y, pd_error *err)
{
    point_ctx *c = ctx;
    pd_impact_result r;
    pd_status rc = pd_cli_solve_impact(c->mat, c->mesh, c->density_kg_m3, c->diameter_m, v, &r, err);
    if (rc == PD_OK && c->depth) /* a perforated block counts as past the upper limit */
        *y = r.end == PD_END_PERFORATED ? fmax(1.0, r.max_penetration_m / c->diameter_m)
                                        : r.max_penetration_m / c->diameter_m;
    else if (rc == PD_OK && !isfinite(r.eta))
        rc = pd_fail(err, PD_ENUMERIC, "no eta at %.1f m/s: the impact ended %s", v, pd_impact_end_str(r.end));
    else if (rc == PD_OK)
        *y = r.eta;
    pd_impact_result_free(&r);
    return rc;
}

static cJSON *evals_json(const pd_critvel_result *r, const char *name)
{
    cJSON *a = cJSON_CreateArray();
    for (int i = 0; i < r->n_evals; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddNumberToObject(o, "velocity_m_s", r->x[i]);
        cJSON_AddNumberToObject(o, name, r->y[i]);
        cJSON_AddItemToArray(a, o);
    }
    return a;
}

typedef struct run_opts {
    pd_critvel_options search;
    int upper, check, has_process;
    double upper_to;
    const char *interval_dir;
    pd_nozzle_input process;
} run_opts;

/* One diameter: the critical velocity and what was asked about it, as a JSON object (NULL on failure,
 * message printed). */
static cJSON *one_diameter(const pd_material_set *mat, pd_mesh_level mesh, double rho, double d_um, const run_opts *ro)
{
    pd_error err;
    double thr = mat->eta_threshold > 0 ? mat->eta_threshold : 0.8;
    point_ctx c = {.mat = mat, .mesh = mesh, .density_kg_m3 = rho, .diameter_m = 1e-6 * d_um};
    pd_critvel_result r;
    if (pd_critvel_find(response, &c, thr, &ro->search, &r, &err)) {
        fprintf(stderr, "polydep critical-velocity: %g um: %s\n", d_um, err.msg);
        return NULL;
    }
    cJSON *o = cJSON_CreateObject(), *w = NULL;
    cJSON_AddNumberToObject(o, "diameter_um", d_um);
    cJSON_AddStringToObject(o, "outcome", pd_critvel_outcome_str(r.outcome));
    w = cJSON_AddArrayToObject(o, "warnings");
    char msg[256];
    if (r.outcome == PD_CRITVEL_FOUND) {
        cJSON_AddNumberToObject(o, "critical_velocity_m_s", r.x_crit);
        pd_json_add_pair(o, "bracket_m_s", r.bracket_lo, r.bracket_hi);
        pd_json_add_pair(o, "bracket_eta", r.y_lo, r.y_hi);
        if (r.x_crit < VALIDATED_LO_M_S || r.x_crit > VALIDATED_HI_M_S) {
            snprintf(msg, sizeof msg, "the critical velocity %.0f m/s lies outside the 200-400 m/s the paper measured",
                     r.x_crit);
            cJSON_AddItemToArray(w, cJSON_CreateString(msg));
        }
    } else {
        cJSON_AddNullToObject(o, "critical_velocity_m_s");
        if (r.outcome == PD_CRITVEL_BELOW_RANGE)
            snprintf(msg, sizeof msg, "eta already reaches %g at %g m/s: the critical velocity lies below the range",
                     thr, ro->search.x_lo);
        else
            snprintf(msg, sizeof msg, "eta stays below %g up to %g m/s: no crossing in the range", thr,
                     ro->search.x_hi);
        cJSON_AddItemToArray(w, cJSON_CreateString(msg));
    }
    cJSON_AddItemToObject(o, "evaluations", evals_json(&r, "eta"));
    if (r.outcome == PD_CRITVEL_FOUND && ro->interval_dir) {
        pd_cli_interval iv;
        if (pd_cli_eta_interval(mat, ro->interval_dir, mesh, rho, c.diameter_m, r.x_crit, &iv, &err)) {
            fprintf(stderr, "polydep critical-velocity: interval: %s\n", err.msg);
            cJSON_Delete(o);
            return NULL;
        }
        double vlo, vhi;
        if (pd_critvel_interval(&r, iv.eta - iv.lo, iv.hi - iv.eta, &vlo, &vhi, &err) == PD_OK)
            pd_json_add_pair(o, "interval_m_s", vlo, vhi);
        else
            cJSON_AddItemToArray(w, cJSON_CreateString(err.msg));
        cJSON *p = cJSON_AddObjectToObject(o, "interval_parts");
        cJSON_AddNumberToObject(p, "eta_at_critical_velocity", iv.eta);
        pd_json_add_pair(p, "eta_interval", iv.lo, iv.hi);
        if (iv.has_finer) cJSON_AddNumberToObject(p, "eta_finer_mesh", iv.eta_finer);
        cJSON_AddNumberToObject(p, "members", iv.n_members);
        if (iv.n_members) pd_json_add_pair(p, "member_eta_range", iv.parts.material_lo, iv.parts.material_hi);
        cJSON_AddNumberToObject(p, "slope_per_m_s", (r.sample_y_hi - r.sample_y_lo) / (r.sample_hi - r.sample_lo));
    }
    if (r.outcome == PD_CRITVEL_FOUND && ro->check) {
        double e[2];
        for (int s = 0; s < 2; s++) {
            if (response(&c, r.x_crit + (s ? 10.0 : -10.0), &e[s], &err)) {
                fprintf(stderr, "polydep critical-velocity: check: %s\n", err.msg);
                cJSON_Delete(o);
                return NULL;
            }
        }
        cJSON *k = cJSON_AddObjectToObject(o, "check");
        cJSON_AddNumberToObject(k, "eta_minus_10_m_s", e[0]);
        cJSON_AddNumberToObject(k, "eta_plus_10_m_s", e[1]);
        cJSON_AddBoolToObject(k, "consistent", e[0] < thr && e[1] > thr);
    }
    if (ro->upper) {
        point_ctx u = c;
        u.depth = 1;
        pd_critvel_options uo = ro->search;
        uo.x_lo = r.outcome == PD_CRITVEL_FOUND ? r.bracket_hi : ro->search.x_lo;
        uo.x_hi = ro->upper_to;
        uo.step = 2 * ro->search.step;
        pd_critvel_result ur;
        if (pd_critvel_find(response, &u, 1.0, &uo, &ur, &err)) {
            fprintf(stderr, "polydep critical-velocity: upper limit: %s\n", err.msg);
            cJSON_Delete(o);
            return NULL;
        }
        cJSON *k = cJSON_AddObjectToObject(o, "upper_limit");
        cJSON_AddStringToObject(k, "criterion", "crater deeper than the particle diameter, or the block perforated");
        cJSON_AddStringToObject(k, "outcome", pd_critvel_outcome_str(ur.outcome));
        if (ur.outcome == PD_CRITVEL_FOUND) {
            cJSON_AddNumberToObject(k, "velocity_m_s", ur.x_crit);
            pd_json_add_pair(k, "bracket_m_s", ur.bracket_lo, ur.bracket_hi);
        } else
            cJSON_AddNullToObject(k, "velocity_m_s");
        cJSON_AddItemToObject(k, "evaluations", evals_json(&ur, "penetration_over_diameter"));
    }
    if (r.outcome == PD_CRITVEL_FOUND && ro->has_process) {
        pd_nozzle_input in = ro->process;
        in.particle_density_kg_m3 = rho;
        in.particle_diameter_m = c.diameter_m;
        double plo = in.geometry.p0_min_pa > 0 ? in.geometry.p0_min_pa : 0.4e6;
        double phi = in.geometry.p0_max_pa > 0 ? in.geometry.p0_max_pa : 5e6;
        pd_critvel_result pr;
        if (pd_critvel_pressure(&in, r.x_crit, plo, phi, (phi - plo) / 12, 1e3, &pr, &err)) {
            fprintf(stderr, "polydep critical-velocity: lowest pressure: %s\n", err.msg);
            cJSON_Delete(o);
            return NULL;
        }
        cJSON *k = cJSON_AddObjectToObject(o, "lowest_pressure");
        cJSON_AddStringToObject(k, "gas", pd_nozzle_gas_name(in.gas));
        cJSON_AddStringToObject(k, "nozzle", in.geometry.name);
        cJSON_AddNumberToObject(k, "temperature_c", in.t0_k - 273.15);
        cJSON_AddNumberToObject(k, "standoff_mm", 1e3 * in.standoff_m);
        cJSON_AddStringToObject(k, "outcome", pd_critvel_outcome_str(pr.outcome));
        pd_json_add_pair(k, "searched_mpa", plo / 1e6, phi / 1e6);
        if (pr.outcome == PD_CRITVEL_FOUND)
            cJSON_AddNumberToObject(k, "pressure_mpa", pr.x_crit / 1e6);
        else if (pr.outcome == PD_CRITVEL_BELOW_RANGE)
            cJSON_AddNumberToObject(k, "pressure_mpa", plo / 1e6);
        else
            cJSON_AddNullToObject(k, "pressure_mpa");
    }
    return o;
}

/* eta at v for a size slice of the powder: a direct solve at the slice's diameter. */
static pd_status size_response(void *ctx, double diameter_m, double v, double *y, pd_error *err)
{
    point_ctx *c = ctx;
    c->diameter_m = diameter_m;
    return response(c, v, y, err);
}

/* A powder: the critical velocity of each of n equal-mass slices and the velocities of the mass fractions
 * q[0..nq), into doc. 0, or the exit status after a message. */
static int powder_run(cJSON *doc, const pd_material_set *mat, pd_mesh_level mesh, double rho, const pd_cli_powder *pw,
                      int n, const double *q, int nq, const pd_critvel_options *search)
{
    const char *cmd = "critical-velocity";
    pd_error err;
    pd_psd_node nodes[PD_PSD_MAX_NODES];
    if (pd_psd_nodes(&pw->psd, (size_t)n, nodes, &err)) {
        fprintf(stderr, "polydep %s: %s\n", cmd, err.msg);
        return 2;
    }
    point_ctx c = {.mat = mat, .mesh = mesh, .density_kg_m3 = rho};
    pd_critvel_powder_result r;
    double thr = mat->eta_threshold > 0 ? mat->eta_threshold : 0.8;
    pd_status rc = pd_critvel_powder(size_response, &c, thr, search, nodes, (size_t)n, q, (size_t)nq, &r, &err);
    if (rc) {
        fprintf(stderr, "polydep %s: %s\n", cmd, err.msg);
        return rc == PD_EINVAL ? 2 : 1;
    }
    cJSON_AddStringToObject(doc, "powder", pw->powder);
    if (pd_critvel_doc_powder(doc, &pw->psd, nodes, &r, &err)) {
        fprintf(stderr, "polydep %s: %s\n", cmd, err.msg);
        return 1;
    }
    cJSON *w = cJSON_AddArrayToObject(doc, "warnings");
    for (size_t i = 0; i < r.n_fractions; i++) {
        double v = r.fraction_x[i];
        char msg[200];
        if (r.fraction_outcome[i] != PD_CRITVEL_FOUND)
            snprintf(msg, sizeof msg, "%g %% of the mass: %s the searched %g-%g m/s", 100 * r.fraction[i],
                     r.fraction_outcome[i] == PD_CRITVEL_BELOW_RANGE ? "deposits already at the bottom of"
                                                                     : "does not deposit within",
                     search->x_lo, search->x_hi);
        else if (v < VALIDATED_LO_M_S || v > VALIDATED_HI_M_S)
            snprintf(msg, sizeof msg, "%g %% of the mass: %.0f m/s lies outside the 200-400 m/s the paper measured",
                     100 * r.fraction[i], v);
        else
            continue;
        pd_json_add(w, NULL, cJSON_CreateString(msg));
    }
    return 0;
}

int pd_cmd_critical_velocity(int argc, char **argv)
{
    const char *cmd = "critical-velocity", *substrate = "pa6", *format = "json";
    double density = NAN, diam[MAX_DIAMETERS];
    int n_diam = 0;
    pd_mesh_level mesh = PD_MESH_STANDARD;
    run_opts ro = {.search = {.x_lo = 100, .x_hi = 1000, .step = 50, .tol = 1}, .upper_to = 1500};
    pd_nozzle_input_default(&ro.process);
    int format_i = 0;
    pd_cli_powder pw;
    pd_cli_powder_init(&pw);
    int n_nodes = PD_CRITVEL_POWDER_NODES, n_fractions = 2;
    double fractions[PD_CRITVEL_FRACTIONS_MAX] = {0.5, 0.9};
    const pd_cli_opt opts[] = {
        PD_CLI_PARTICLE_ROWS(&density),
        pd_cli_row_diameter_um(diam, &n_diam),
        {.name = "--diameters",
         .kind = PD_CLI_LIST,
         .dst = diam,
         .lo = 1,
         .hi = 200,
         .max = MAX_DIAMETERS,
         .count = &n_diam,
         .unit = "UM,UM...",
         .help = "particle diameters in um, up to 16: the window per diameter"},
        pd_cli_row_substrate(&substrate),
        pd_cli_row_mesh(&mesh),
        {.name = "--from",
         .kind = PD_CLI_NUMBER,
         .dst = &ro.search.x_lo,
         .lo = 10,
         .hi = 3000,
         .unit = "V",
         .help = "lowest velocity searched, m/s (100)"},
        {.name = "--to",
         .kind = PD_CLI_NUMBER,
         .dst = &ro.search.x_hi,
         .lo = 10,
         .hi = 3000,
         .unit = "V",
         .help = "highest velocity searched, m/s (1000)"},
        {.name = "--step",
         .kind = PD_CLI_NUMBER,
         .dst = &ro.search.step,
         .lo = 1,
         .hi = 1000,
         .unit = "V",
         .help = "sampling step, m/s (50)"},
        {.name = "--tol",
         .kind = PD_CLI_NUMBER,
         .dst = &ro.search.tol,
         .lo = 0.01,
         .hi = 100,
         .unit = "V",
         .help = "tolerance, m/s (1)"},
        {.name = "--upper",
         .kind = PD_CLI_FLAG,
         .dst = &ro.upper,
         .help = "also the window's upper limit: the lowest velocity (up to --upper-to)\nat which the crater "
                 "gets deeper than the particle diameter"},
        {.name = "--upper-to",
         .kind = PD_CLI_NUMBER,
         .dst = &ro.upper_to,
         .lo = 10,
         .hi = 3000,
         .unit = "V",
         .help = "the upper limit's search bound, m/s (1500)"},
        {.name = "--interval",
         .kind = PD_CLI_TEXT,
         .dst = &ro.interval_dir,
         .unit = "DIR",
         .help = "the interval of v_cr: eta at v_cr on the next finer mesh and with the\nensemble members "
                 "DIR/ID_mNN.json (schema/calibration/pa6_ensemble)"},
        {.name = "--check",
         .kind = PD_CLI_FLAG,
         .dst = &ro.check,
         .help = "solve at v_cr - 10 and v_cr + 10 m/s and report both etas"},
        {.name = "--format",
         .kind = PD_CLI_CHOICE,
         .dst = &format_i,
         .choices = format_names,
         .help = "csv: one row per diameter (json)"},
        {.kind = PD_CLI_HEADING,
         .help = "  a powder in place of --diameter (with --from ... --tol; not with the options above them):"},
        PD_CLI_POWDER_ROWS(&pw),
        {.name = "--nodes",
         .kind = PD_CLI_INT,
         .dst = &n_nodes,
         .lo = 1,
         .hi = PD_PSD_MAX_NODES,
         .unit = "N",
         .help = "equal-mass size slices, each one critical-velocity search (9)"},
        {.name = "--mass-fractions",
         .kind = PD_CLI_LIST,
         .dst = fractions,
         .lo = 0,
         .hi = 1,
         .max = PD_CRITVEL_FRACTIONS_MAX,
         .count = &n_fractions,
         .unit = "Q[,Q...]",
         .help = "the shares of the mass asked for, each in (0, 1) (0.5,0.9)"},
        {.kind = PD_CLI_HEADING,
         .help = "  spray settings (any of them: also the lowest inlet pressure, searched over the nozzle's range):"},
        PD_CLI_PROCESS_ROWS(&ro.process, &ro.has_process),
        {0},
    };
    int prc = pd_cli_parse(cmd, opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (prc) return prc < 0 ? 0 : prc;
    format = format_names[format_i];
    if ((prc = pd_cli_powder_finish(cmd, &pw))) return prc;
    int powder = pw.powder != NULL;
    if (powder && isnan(density) && pw.rho_kg_m3 > 0) density = 1e-3 * pw.rho_kg_m3; /* the --powder's */
    if (powder && n_diam) {
        fprintf(stderr, "polydep %s: give --diameter (or --diameters) or a powder (--powder, --psd, --d50), not both\n",
                cmd);
        return 2;
    }
    if (isnan(density) || (n_diam < 1 && !powder)) {
        fprintf(stderr,
                "polydep %s: --density (or --material) and --diameter (or --diameters, or a powder) are required\n",
                cmd);
        pd_cli_usage(stderr, synopsis, opts, NULL);
        return 2;
    }
    if (powder && (ro.upper || ro.check || ro.interval_dir || ro.has_process || format_i != 0)) {
        fprintf(stderr,
                "polydep %s: a powder gives the mass fractions' velocities only: not with --upper, --check, "
                "--interval, --format csv or the spray settings\n",
                cmd);
        return 2;
    }
    for (int i = 0; powder && i < n_fractions; i++)
        if (!(fractions[i] > 0 && fractions[i] < 1)) {
            fprintf(stderr, "polydep %s: --mass-fractions: each lies strictly between 0 and 1 (0.9: 90 %%), got %g\n",
                    cmd, fractions[i]);
            return 2;
        }
    if (ro.upper && !(ro.upper_to > ro.search.x_lo)) {
        fprintf(stderr, "polydep %s: --upper-to must lie above --from\n", cmd);
        return 2;
    }
    pd_material_set mat;
    int ms = pd_cli_substrate_load(cmd, substrate, &mat);
    if (ms) return ms;
    cJSON *doc = cJSON_CreateObject(), *rows = NULL;
    cJSON_AddStringToObject(doc, "substrate", mat.id);
    cJSON_AddStringToObject(doc, "substrate_version", mat.version);
    cJSON_AddNumberToObject(doc, "density_g_cm3", density);
    cJSON_AddStringToObject(doc, "mesh", pd_mesh_level_str(mesh));
    cJSON_AddNumberToObject(doc, "eta_threshold", mat.eta_threshold > 0 ? mat.eta_threshold : 0.8);
    pd_json_add_pair(doc, "searched_m_s", ro.search.x_lo, ro.search.x_hi);
    if (n_diam > 1) rows = cJSON_AddArrayToObject(doc, "window");
    int rc = 0;
    if (powder) {
        rc = powder_run(doc, &mat, mesh, 1000 * density, &pw, n_nodes, fractions, n_fractions, &ro.search);
        pd_material_free(&mat);
        if (rc) {
            cJSON_Delete(doc);
            return rc;
        }
        return pd_cli_print_json(doc);
    }
    for (int k = 0; k < n_diam && !rc; k++) {
        cJSON *one = one_diameter(&mat, mesh, 1000 * density, diam[k], &ro);
        if (!one) {
            rc = 1;
            break;
        }
        if (rows)
            cJSON_AddItemToArray(rows, one);
        else /* one diameter: its fields at the top level */
            pd_json_move_members(doc, one);
    }
    if (!rc && !strcmp(format, "csv")) {
        printf("diameter_um,critical_velocity_m_s,bracket_lo_m_s,bracket_hi_m_s,interval_lo_m_s,interval_hi_m_s,"
               "upper_limit_m_s\n");
        for (int k = 0; k < n_diam; k++) {
            cJSON *row = rows ? cJSON_GetArrayItem(rows, k) : doc;
            cJSON *b = cJSON_GetObjectItem(row, "bracket_m_s"), *iv = cJSON_GetObjectItem(row, "interval_m_s");
            cJSON *vc = cJSON_GetObjectItem(row, "critical_velocity_m_s"),
                  *up = cJSON_GetObjectItem(row, "upper_limit");
            cJSON *uv = up ? cJSON_GetObjectItem(up, "velocity_m_s") : NULL;
            printf("%g", diam[k]);
            const cJSON *cells[6] = {vc,
                                     b ? cJSON_GetArrayItem(b, 0) : NULL,
                                     b ? cJSON_GetArrayItem(b, 1) : NULL,
                                     iv ? cJSON_GetArrayItem(iv, 0) : NULL,
                                     iv ? cJSON_GetArrayItem(iv, 1) : NULL,
                                     uv};
            for (int j = 0; j < 6; j++)
                if (cells[j] && cJSON_IsNumber(cells[j]))
                    printf(",%.1f", cells[j]->valuedouble);
                else
                    printf(",");
            printf("\n");
        }
        cJSON_Delete(doc);
    } else if (!rc)
        rc = pd_cli_print_json(doc);
    else
        cJSON_Delete(doc);
    pd_material_free(&mat);
    return rc;
}
