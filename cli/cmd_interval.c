/* cmd_interval.c — `polydep eta-interval`: eta at one point with its interval from solves (the next
 * finer mesh level, the material ensemble; eta_interval.h, cli_solve.h), the three-way verdict and the
 * deposition probability widened by the interval (coverage.h). docs/critical-velocity.md sec. 4. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "cli_args.h"
#include "cli_solve.h"
#include "commands.h"
#include "polydep/coverage.h"

static const char synopsis[] =
    "usage: polydep eta-interval (--density G_CM3 | --material Cu) --diameter UM --velocity M_S [options]\n";

int pd_cmd_eta_interval(int argc, char **argv)
{
    const char *cmd = "eta-interval", *substrate = "pa6", *dir = NULL;
    double density = NAN, diameter = NAN, velocity = NAN;
    pd_mesh_level mesh = PD_MESH_STANDARD;
    const pd_cli_opt opts[] = {
        PD_CLI_PARTICLE_ROWS(&density),
        pd_cli_row_diameter_um(&diameter, NULL),
        {.name = "--velocity",
         .kind = PD_CLI_NUMBER,
         .dst = &velocity,
         .lo = 10,
         .hi = 3000,
         .unit = "M_S",
         .help = "impact velocity in m/s"},
        pd_cli_row_substrate(&substrate),
        pd_cli_row_mesh(&mesh),
        {.name = "--ensemble",
         .kind = PD_CLI_TEXT,
         .dst = &dir,
         .unit = "DIR",
         .help = "members DIR/ID_mNN.json (none: no material part)"},
        {0},
    };
    int rc = pd_cli_parse(cmd, opts, argc, argv);
    if (rc < 0) pd_cli_usage(stdout, synopsis, opts, NULL);
    if (rc) return rc < 0 ? 0 : rc;
    if (isnan(density) || isnan(diameter) || isnan(velocity)) {
        fprintf(stderr, "polydep %s: --density (or --material), --diameter and --velocity are required\n", cmd);
        pd_cli_usage(stderr, synopsis, opts, NULL);
        return 2;
    }
    pd_material_set mat;
    pd_error err;
    int ms = pd_cli_substrate_load(cmd, substrate, &mat);
    if (ms) return ms;
    pd_cli_interval iv;
    if (pd_cli_eta_interval(&mat, dir, mesh, 1000 * density, 1e-6 * diameter, velocity, &iv, &err)) {
        fprintf(stderr, "polydep %s: %s\n", cmd, err.msg);
        pd_material_free(&mat);
        return 1;
    }
    double thr = mat.eta_threshold > 0 ? mat.eta_threshold : 0.8;
    pd_coverage_model cm;
    pd_coverage_model_default(&cm);
    cm.eta_threshold = thr;
    double p_point = pd_coverage_probability(&cm, iv.eta), s = pd_eta_interval_sd(iv.eta, iv.lo, iv.hi, thr);
    cm.eta_width = sqrt(cm.eta_width * cm.eta_width + s * s);
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "substrate", mat.id);
    cJSON_AddStringToObject(o, "substrate_version", mat.version);
    cJSON_AddNumberToObject(o, "density_g_cm3", density);
    cJSON_AddNumberToObject(o, "diameter_um", diameter);
    cJSON_AddNumberToObject(o, "velocity_m_s", velocity);
    cJSON_AddStringToObject(o, "mesh", pd_mesh_level_str(mesh));
    cJSON_AddNumberToObject(o, "eta", iv.eta);
    cJSON *a = cJSON_AddArrayToObject(o, "eta_interval");
    cJSON_AddItemToArray(a, cJSON_CreateNumber(iv.lo));
    cJSON_AddItemToArray(a, cJSON_CreateNumber(iv.hi));
    cJSON_AddNumberToObject(o, "eta_threshold", thr);
    cJSON_AddStringToObject(o, "verdict", pd_eta_verdict_str(pd_eta_verdict_of(iv.lo, iv.hi, thr)));
    cJSON_AddStringToObject(o, "point_verdict", iv.eta > thr ? "deposit" : "rebound");
    cJSON_AddNumberToObject(o, "deposition_probability", pd_coverage_probability(&cm, iv.eta));
    cJSON_AddNumberToObject(o, "point_deposition_probability", p_point);
    cJSON *parts = cJSON_AddObjectToObject(o, "interval_parts");
    if (iv.has_finer) {
        cJSON *d = cJSON_AddObjectToObject(parts, "discretisation");
        cJSON_AddStringToObject(d, "finer_mesh", pd_mesh_level_str((pd_mesh_level)(mesh + 1)));
        cJSON_AddNumberToObject(d, "eta_finer", iv.eta_finer);
        cJSON_AddNumberToObject(d, "half_width", iv.parts.discretisation);
    }
    if (iv.n_members) {
        cJSON *m = cJSON_AddObjectToObject(parts, "material");
        cJSON_AddNumberToObject(m, "members", iv.n_members);
        cJSON_AddNumberToObject(m, "eta_min", iv.parts.material_lo);
        cJSON_AddNumberToObject(m, "eta_max", iv.parts.material_hi);
        cJSON *e = cJSON_AddArrayToObject(m, "member_eta");
        for (int i = 0; i < iv.n_members; i++)
            cJSON_AddItemToArray(e, cJSON_CreateNumber(iv.member_eta[i]));
    }
    pd_material_free(&mat);
    return pd_cli_print_json(o);
}
