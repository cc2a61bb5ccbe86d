/* cmd_nozzle.c — `polydep nozzle`: impact velocity per particle size from the spray settings
 * (solver/nozzle.c), printed as JSON. */
#include <stdio.h>
#include <gsl/gsl_errno.h>
#include <string.h>
#include "cli_args.h"
#include "commands.h"
#include "polydep/nozzle.h"

#define MAX_SIZES 64

static void usage(FILE *out)
{
    fprintf(out,
            "usage: polydep nozzle [process options] --diameter UM[,UM...] [--density G_CM3]\n"
            "  --diameter UM[,UM...]       particle diameters in um (30)\n"
            "  --density G_CM3             particle density (8.96, Cu)\n"
            "%s"
            "Pressures are absolute. The presets are generic nozzles, not a vendor's drawing.\n",
            pd_cli_process_usage);
}

int pd_cmd_nozzle(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* the solver checks GSL return codes; this is the CLI's main */
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    double d_um[MAX_SIZES] = {30};
    int nd = 1;
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            usage(stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            fprintf(stderr, "polydep nozzle: %s needs a value\n", opt);
            return 2;
        }
        const char *val = argv[++i];
        int r = pd_cli_process_option("nozzle", opt, val, &in);
        if (r < 0) return 2;
        if (r > 0) continue;
        if (strcmp(opt, "--diameter") == 0) {
            if ((nd = pd_cli_number_list("nozzle", opt, val, 0.1, 1000, d_um, MAX_SIZES)) < 0) return 2;
        } else if (strcmp(opt, "--density") == 0) {
            double rho;
            if (pd_cli_number("nozzle", opt, val, 0.1, 30, &rho)) return 2;
            in.particle_density_kg_m3 = rho * 1e3;
        } else {
            fprintf(stderr, "polydep nozzle: unknown option '%s'\n", opt);
            usage(stderr);
            return 2;
        }
    }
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
