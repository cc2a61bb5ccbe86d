/* cmd_nozzle.c — `polydep nozzle`: impact velocity per particle size from the spray settings
 * (solver/nozzle.c), printed as JSON. */
#include <math.h>
#include <stdio.h>
#include <gsl/gsl_errno.h>
#include "cli_args.h"
#include "commands.h"
#include "polydep/nozzle.h"

#define MAX_SIZES 64

static const char synopsis[] =
    "usage: polydep nozzle [process options] --diameter UM[,UM...] [--density G_CM3 | --material ID]\n"
    "  The particle is copper (8.96 g/cm3) unless --density or --material says otherwise.\n";
static const char footer[] = "Pressures are absolute. The presets are generic nozzles, not a vendor's drawing.\n";

int pd_cmd_nozzle(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* the solver checks GSL return codes; this is the CLI's main */
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    double d_um[MAX_SIZES] = {30}, density_g_cm3 = NAN;
    int nd = 1;
    const pd_cli_opt opts[] = {
        {.name = "--diameter",
         .kind = PD_CLI_LIST,
         .dst = d_um,
         .lo = 0.1,
         .hi = 1000,
         .max = MAX_SIZES,
         .count = &nd,
         .unit = "UM[,UM...]",
         .help = "particle diameters in um (30)"},
        PD_CLI_PARTICLE_ROWS(&density_g_cm3),
        PD_CLI_PROCESS_ROWS(&in, NULL),
        {0},
    };
    int rc = pd_cli_parse("nozzle", opts, argc, argv);
    if (rc < 0) pd_cli_usage(stdout, synopsis, opts, footer);
    if (rc) return rc < 0 ? 0 : rc;
    if (!isnan(density_g_cm3)) in.particle_density_kg_m3 = density_g_cm3 * 1e3;
    cJSON *out = cJSON_CreateObject();
    cJSON *parts = cJSON_CreateArray();
    cJSON *warn = cJSON_CreateArray();
    if (!out || !parts || !warn) {
        cJSON_Delete(out);
        cJSON_Delete(parts);
        cJSON_Delete(warn);
        fprintf(stderr, "polydep nozzle: out of memory\n");
        return 1;
    }
    pd_nozzle_result r = {0};
    for (int k = 0; k < nd; k++) {
        pd_error e;
        in.particle_diameter_m = d_um[k] * 1e-6;
        if (pd_nozzle_solve(&in, &r, &e)) {
            fprintf(stderr, "polydep nozzle: %s\n", e.msg);
            cJSON_Delete(out);
            cJSON_Delete(parts);
            cJSON_Delete(warn);
            return 1;
        }
        cJSON *p = cJSON_CreateObject();
        cJSON_AddNumberToObject(p, "diameter_um", d_um[k]);
        cJSON_AddNumberToObject(p, "exit_velocity_m_s", r.particle_exit_velocity_m_s);
        cJSON_AddNumberToObject(p, "velocity_m_s", r.impact_velocity_m_s);
        cJSON_AddItemToArray(parts, p);
        pd_cli_warnings_json(warn, r.warnings, PD_NOZ_WARN_COUNT, pd_nozzle_warning_str);
    }
    pd_cli_nozzle_json(out, &in, &r);
    cJSON_AddNumberToObject(out, "density_g_cm3", in.particle_density_kg_m3 * 1e-3);
    cJSON_AddItemToObject(out, "particles", parts);
    cJSON_AddItemToObject(out, "warnings", warn);
    return pd_cli_print_json(out);
}
