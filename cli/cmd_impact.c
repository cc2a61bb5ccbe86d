/* cmd_impact.c — `polydep impact`: one particle impact, summary as JSON on stdout (solver: impact.h).
 * Units at this edge: density g/cm3, diameter um, velocity m/s, Young's modulus GPa; SI inside. */
#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli_args.h"
#include "cli_solve.h"
#include "commands.h"
#include "jsonutil.h"
#include "materials.h"
#include "polydep/impact.h"
#include "polydep/team.h"
#include "warnings.h"

/* A progress line on stderr for an impact that takes longer than a second and a half: "impact: 42 %",
 * rewritten in place at most every half second. */
typedef struct progress_line {
    double t0_s, last_s;
    int shown;
} progress_line;

static int show_progress(void *ctx, double fraction)
{
    progress_line *p = ctx;
    double now = pd_cli_monotonic_s();
    if (now - p->t0_s < 1.5 || now - p->last_s < 0.5) return 0;
    p->last_s = now;
    p->shown = 1;
    fprintf(stderr, "\rpolydep impact: %3.0f %% of the simulated time, %.0f s", 100 * fraction, now - p->t0_s);
    fflush(stderr);
    return 0;
}

static const char synopsis[] = "usage: polydep impact --density G_CM3 --diameter UM --velocity M_S [options]\n";

static int write_history(const char *path, const pd_impact_result *r)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        fprintf(stderr, "polydep impact: cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    fprintf(f, "t_s,kinetic_particle_j,kinetic_substrate_j,strain_j,plastic_j,artificial_j,viscous_j,friction_j,"
               "contact_j,remap_j,total_j\n");
    for (size_t i = 0; i < r->n_history; i++) {
        const pd_impact_energy *e = &r->history[i];
        fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", e->t_s, e->kinetic_particle_j,
                e->kinetic_substrate_j, e->strain_j, e->plastic_j, e->artificial_j, e->viscous_j, e->friction_j,
                e->contact_j, e->remap_j, e->total_j);
    }
    if (fclose(f)) {
        fprintf(stderr, "polydep impact: error writing %s\n", path);
        return 1;
    }
    return 0;
}

int pd_cmd_impact(int argc, char **argv)
{
    pd_impact_input in;
    pd_impact_input_defaults(&in);
    const char *substrate = "pa6", *history = NULL;
    double density = NAN, diameter = NAN, velocity = NAN, youngs = NAN, poisson = NAN, sub_density = NAN;
    double failure = NAN;
#define ANY_NUMBER .kind = PD_CLI_NUMBER, .lo = -HUGE_VAL, .hi = HUGE_VAL
    const pd_cli_opt opts[] = {
        PD_CLI_PARTICLE_ROWS(&density),
        {.name = "--diameter", ANY_NUMBER, .dst = &diameter, .unit = "UM", .help = "particle diameter (required)"},
        {.name = "--velocity", ANY_NUMBER, .dst = &velocity, .unit = "M_S", .help = "impact velocity (required)"},
        pd_cli_row_substrate(&substrate),
        {.name = "--youngs-gpa",
         ANY_NUMBER,
         .dst = &youngs,
         .unit = "E",
         .help = "--substrate elastic (neo-Hookean, for verification): Young's modulus"},
        {.name = "--poisson", ANY_NUMBER, .dst = &poisson, .unit = "NU", .help = "elastic substrate: Poisson's ratio"},
        {.name = "--substrate-density",
         ANY_NUMBER,
         .dst = &sub_density,
         .unit = "G_CM3",
         .help = "substrate density (a material set: the set's)"},
        pd_cli_row_method(&in.method),
        {.name = "--failure-strain",
         ANY_NUMBER,
         .dst = &failure,
         .unit = "EPS",
         .help = "erosion: von Mises log strain for element deletion (1.0; 0: none)"},
        {.name = "--friction", ANY_NUMBER, .dst = &in.friction, .unit = "MU", .help = "Coulomb coefficient (0.25)"},
        pd_cli_row_mesh(&in.mesh),
        {.name = "--width-radii",
         ANY_NUMBER,
         .dst = &in.width_radii,
         .unit = "W",
         .help = "substrate width in particle radii (5)"},
        {.name = "--depth-radii",
         ANY_NUMBER,
         .dst = &in.depth_radii,
         .unit = "D",
         .help = "substrate depth in particle radii (0: automatic)"},
        {.name = "--time-limit",
         ANY_NUMBER,
         .dst = &in.time_limit_d_over_v,
         .unit = "T",
         .help = "simulated time limit in diameters / velocity (8)"},
        {.name = "--history",
         .kind = PD_CLI_TEXT,
         .dst = &history,
         .unit = "FILE.csv",
         .help = "write the energy history (J, full ring) as CSV"},
        {.name = "--threads",
         .kind = PD_CLI_INT,
         .dst = &in.threads,
         .lo = 1,
         .hi = PD_TEAM_MAX,
         .unit = "N",
         .help = "threads for this impact's element loop, 1..16 (1); the answer is\nbit-identical for any N"},
        {0},
    };
#undef ANY_NUMBER
    int prc = pd_cli_parse("impact", opts, argc, argv);
    if (prc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (prc) return prc < 0 ? 0 : prc;
    if (isnan(density) || isnan(diameter) || isnan(velocity)) {
        fprintf(stderr, "polydep impact: --density, --diameter and --velocity are required\n");
        pd_cli_usage(stderr, synopsis, opts, NULL);
        return 2;
    }
    pd_material_set mat;
    memset(&mat, 0, sizeof mat);
    if (strcmp(substrate, "elastic") == 0) {
        if (isnan(youngs) || isnan(poisson) || isnan(sub_density)) {
            fprintf(stderr, "polydep impact: --substrate elastic needs --youngs-gpa, --poisson and "
                            "--substrate-density\n");
            return 2;
        }
        in.tnm = NULL;
        in.elastic_youngs_pa = 1e9 * youngs;
        in.elastic_poisson = poisson;
        in.substrate_density_kg_m3 = 1000 * sub_density;
    } else {
        /* a material set (core/materials.h): its TNM parameters, density and failure strain */
        int ms = pd_cli_substrate_load("impact", substrate, &mat);
        if (ms) return ms;
        in.tnm = &mat.tnm;
        in.substrate_density_kg_m3 = isnan(sub_density) ? mat.density_kg_m3 : 1000 * sub_density;
        in.failure_strain = mat.failure_strain;
    }
    if (!isnan(failure)) in.failure_strain = failure;
    in.particle_density_kg_m3 = 1000 * density; /* g/cm3 -> kg/m3 */
    in.particle_diameter_m = 1e-6 * diameter;   /* um -> m */
    in.velocity_m_s = velocity;
    in.keep_history = history != NULL;
    pd_impact_result r;
    pd_error err = {{0}};
    progress_line pl = {pd_cli_monotonic_s(), -1, 0};
    in.progress = show_progress;
    in.progress_ctx = &pl;
    pd_status st = pd_impact_run(&in, &r, &err);
    if (pl.shown) fprintf(stderr, "\n");
    if (st) {
        fprintf(stderr, "polydep impact: %s (%s)\n", err.msg, pd_status_str(st));
        pd_material_free(&mat);
        return 1;
    }
    int rc = history ? write_history(history, &r) : 0;
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "substrate", in.tnm ? mat.id : "elastic");
    if (in.tnm) cJSON_AddStringToObject(o, "substrate_version", mat.version);
    cJSON_AddNumberToObject(o, "density_g_cm3", density);
    cJSON_AddNumberToObject(o, "diameter_um", diameter);
    cJSON_AddNumberToObject(o, "velocity_m_s", velocity);
    /* what the run used: element deletion is erosion's only (ALE deletes nothing, impact.h) */
    if (in.method == PD_METHOD_EROSION && in.failure_strain > 0)
        cJSON_AddNumberToObject(o, "failure_strain", in.failure_strain);
    else
        cJSON_AddNullToObject(o, "failure_strain");
    cJSON_AddNumberToObject(o, "friction", in.friction);
    cJSON_AddStringToObject(o, "mesh", pd_mesh_level_str(in.mesh));
    cJSON_AddStringToObject(o, "method", pd_impact_method_str(in.method));
    cJSON_AddNumberToObject(o, "depth_radii", r.depth_radii);
    if (isnan(r.eta))
        cJSON_AddNullToObject(o, "eta");
    else
        cJSON_AddNumberToObject(o, "eta", r.eta);
    double eta_c = in.tnm && mat.eta_threshold > 0 ? mat.eta_threshold : 0.8; /* the paper's deposit criterion */
    cJSON_AddNumberToObject(o, "eta_threshold", eta_c);
    /* perforated and unfinished runs say nothing about deposition (docs/impact.md section 5) */
    cJSON_AddStringToObject(o, "verdict", isnan(r.eta) ? "invalid" : r.eta > eta_c ? "deposit" : "rebound");
    if (r.end == PD_END_PERFORATED)
        cJSON_AddStringToObject(o, "warning",
                                "the particle came within one radius of the block's bottom: the answer "
                                "would be the block's, not the substrate's; use a deeper block "
                                "(--depth-radii)");
    else if (r.end == PD_END_UNFINISHED)
        cJSON_AddStringToObject(o, "warning",
                                "the particle was still moving into the substrate at the time limit; "
                                "use a longer --time-limit or a deeper block (--depth-radii)");
    else if (r.end == PD_END_TIME_LIMIT)
        cJSON_AddStringToObject(o, "warning",
                                "the particle was still in contact at the time limit: eta is an upper "
                                "bound; use a longer --time-limit");
    cJSON_AddNumberToObject(o, "rebound_velocity_m_s", r.rebound_velocity_m_s);
    cJSON_AddStringToObject(o, "end", pd_impact_end_str(r.end));
    cJSON_AddNumberToObject(o, "max_penetration_um", 1e6 * r.max_penetration_m);
    cJSON_AddNumberToObject(o, "crater_radius_um", 1e6 * r.crater_radius_m);
    cJSON_AddNumberToObject(o, "eroded_volume_um3", 1e18 * r.eroded_volume_m3);
    cJSON_AddNumberToObject(o, "contact_time_ns", 1e9 * r.contact_time_s);
    cJSON_AddNumberToObject(o, "max_contact_force_n", r.max_contact_force_n);
    cJSON_AddNumberToObject(o, "steps", (double)r.steps);
    cJSON_AddNumberToObject(o, "nodes", (double)r.nodes);
    cJSON_AddNumberToObject(o, "elements", (double)r.elements);
    cJSON_AddNumberToObject(o, "eroded_elements", (double)r.eroded_elements);
    cJSON_AddNumberToObject(o, "distorted_elements", (double)r.distorted_elements);
    cJSON_AddNumberToObject(o, "h_contact_um", 1e6 * r.h_contact_m);
    cJSON_AddNumberToObject(o, "wall_time_s", r.wall_time_s);
    cJSON_AddNumberToObject(o, "energy_drift_frac", r.energy_drift_frac);
    cJSON_AddNumberToObject(o, "artificial_over_internal", r.artificial_over_internal);
    cJSON_AddNumberToObject(o, "remaps", (double)r.remaps);
    cJSON_AddNumberToObject(o, "remap_over_ke0", r.remap_over_ke0);
    cJSON_AddNumberToObject(o, "final_velocity_m_s", r.final_velocity_m_s);
    pd_json_add(o, "energy_final", pd_json_impact_energy(&r.energy_final));
    if (history) cJSON_AddStringToObject(o, "history_csv", history);
    /* the same warnings the API gives for this point */
    cJSON *w = cJSON_AddArrayToObject(o, "warnings");
    char text[400];
    if (in.tnm && pd_warnings_material(mat.id, mat.version, text, sizeof text)[0]) pd_warnings_add_text(w, text);
    pd_warnings_add_point(w, density, diameter, velocity, r.energy_drift_frac);
    if (pd_cli_print_json(o)) rc = 1;
    pd_impact_result_free(&r);
    pd_material_free(&mat);
    return rc;
}
