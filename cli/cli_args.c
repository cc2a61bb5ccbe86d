/* cli_args.c — option helpers for the polydep subcommands (cli_args.h). */
#include "cli_args.h"
#include "polydep/impact.h"
#include "particles.h"
#include "warnings.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int pd_cli_number(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out)
{
    char *end = NULL;
    double v = val ? strtod(val, &end) : NAN;
    if (!val || end == val || *end || !isfinite(v) || v < lo || v > hi) {
        if (isinf(lo) && isinf(hi))
            fprintf(stderr, "polydep %s: %s needs a number, got '%s'\n", cmd, opt, val ? val : "");
        else
            fprintf(stderr, "polydep %s: %s needs a number in %g..%g, got '%s'\n", cmd, opt, lo, hi, val ? val : "");
        return -1;
    }
    *out = v;
    return 0;
}

int pd_cli_number_list(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out, int max)
{
    char buf[512];
    if (!val || strlen(val) >= sizeof buf) {
        fprintf(stderr, "polydep %s: %s needs a comma-separated list\n", cmd, opt);
        return -1;
    }
    strcpy(buf, val);
    int n = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        if (n >= max) {
            fprintf(stderr, "polydep %s: %s takes at most %d values\n", cmd, opt, max);
            return -1;
        }
        if (pd_cli_number(cmd, opt, tok, lo, hi, &out[n])) return -1;
        n++;
    }
    if (n == 0) fprintf(stderr, "polydep %s: %s needs at least one value\n", cmd, opt);
    return n ? n : -1;
}

static int custom_geometry(pd_nozzle_input *in)
{
    if (strcmp(in->geometry.name, "custom") != 0) {
        memset(&in->geometry, 0, sizeof in->geometry);
        strcpy(in->geometry.name, "custom");
        in->geometry.throat_d_m = 2.5e-3;
        in->geometry.exit_d_m = 3.0e-3;
        in->geometry.divergent_len_m = 0.1;
    }
    return 1;
}

int pd_cli_process_option(const char *cmd, const char *opt, const char *val, void *dst)
{
    pd_nozzle_input *in = dst;
    double x;
    pd_error e;
    if (strcmp(opt, "--gas") == 0) {
        if (pd_nozzle_gas_from_name(val, &in->gas, &e)) {
            fprintf(stderr, "polydep %s: %s\n", cmd, e.msg);
            return -1;
        }
        return 0;
    }
    if (strcmp(opt, "--nozzle") == 0) {
        if (pd_nozzle_preset(val, &in->geometry, &e)) {
            fprintf(stderr, "polydep %s: %s\n", cmd, e.msg);
            return -1;
        }
        return 0;
    }
    static const struct {
        const char *opt;
        double lo, hi, scale, offset;
        int what;
    } nums[] = {
        {"--pressure-mpa", 0.01, 20, 1e6, 0, 0}, {"--temperature-c", -100, 1300, 1, 273.15, 1},
        {"--standoff-mm", 0, 500, 1e-3, 0, 2},   {"--ambient-kpa", 1, 1000, 1e3, 0, 3},
        {"--injection-m-s", 0.1, 499, 1, 0, 4},  {"--throat-mm", 0.01, 100, 1e-3, 0, 5},
        {"--exit-mm", 0.01, 200, 1e-3, 0, 6},    {"--divergent-mm", 1, 2000, 1e-3, 0, 7},
    };
    for (size_t i = 0; i < sizeof nums / sizeof nums[0]; i++) {
        if (strcmp(opt, nums[i].opt) != 0) continue;
        if (pd_cli_number(cmd, opt, val, nums[i].lo, nums[i].hi, &x)) return -1;
        x = x * nums[i].scale + nums[i].offset;
        switch (nums[i].what) {
        case 0:
            in->p0_pa = x;
            break;
        case 1:
            in->t0_k = x;
            break;
        case 2:
            in->standoff_m = x;
            break;
        case 3:
            in->ambient_pa = x;
            break;
        case 4:
            in->injection_velocity_m_s = x;
            break;
        case 5:
            custom_geometry(in), in->geometry.throat_d_m = x;
            break;
        case 6:
            custom_geometry(in), in->geometry.exit_d_m = x;
            break;
        default:
            custom_geometry(in), in->geometry.divergent_len_m = x;
            break;
        }
        return 0;
    }
    fprintf(stderr, "polydep %s: %s is not a process option\n", cmd, opt); /* a row naming another option */
    return -1;
}

void pd_cli_nozzle_json(cJSON *obj, const pd_nozzle_input *in, const pd_nozzle_result *r)
{
    cJSON *p = cJSON_AddObjectToObject(obj, "process");
    cJSON_AddStringToObject(p, "gas", pd_nozzle_gas_name(in->gas));
    cJSON_AddNumberToObject(p, "pressure_mpa", in->p0_pa * 1e-6);
    cJSON_AddNumberToObject(p, "temperature_c", in->t0_k - 273.15);
    cJSON_AddStringToObject(p, "nozzle", in->geometry.name);
    cJSON_AddBoolToObject(p, "nozzle_is_generic", strncmp(in->geometry.name, "generic-", 8) == 0);
    cJSON_AddNumberToObject(p, "throat_mm", in->geometry.throat_d_m * 1e3);
    cJSON_AddNumberToObject(p, "exit_mm", in->geometry.exit_d_m * 1e3);
    cJSON_AddNumberToObject(p, "divergent_mm", in->geometry.divergent_len_m * 1e3);
    cJSON_AddNumberToObject(p, "standoff_mm", in->standoff_m * 1e3);
    cJSON *g = cJSON_AddObjectToObject(obj, "gas_flow");
    cJSON_AddNumberToObject(g, "mass_flow_g_s", r->mass_flow_kg_s * 1e3);
    cJSON_AddNumberToObject(g, "exit_mach", r->exit_mach);
    cJSON_AddNumberToObject(g, "exit_velocity_m_s", r->exit_velocity_m_s);
    cJSON_AddNumberToObject(g, "exit_pressure_kpa", r->exit_pressure_pa * 1e-3);
    cJSON_AddNumberToObject(g, "exit_temperature_c", r->exit_temperature_k - 273.15);
    cJSON_AddNumberToObject(g, "jet_velocity_m_s", r->jet_velocity_m_s);
    cJSON_AddNumberToObject(g, "jet_core_mm", r->core_length_m * 1e3);
    cJSON_AddNumberToObject(g, "shock_layer_mm", r->shock_layer_m * 1e3);
}

void pd_cli_warnings_json(cJSON *arr, unsigned flags, int count, const char *(*str)(unsigned))
{
    for (int i = 0; i < count; i++) {
        if (!(flags & (1u << i))) continue;
        pd_warnings_add_text(arr, str(1u << i));
    }
}

double pd_cli_monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int pd_cli_print_json(cJSON *json)
{
    char *text = json ? cJSON_Print(json) : NULL;
    cJSON_Delete(json);
    if (!text) {
        fprintf(stderr, "polydep: out of memory printing JSON\n");
        return 1;
    }
    puts(text);
    cJSON_free(text);
    return 0;
}

int pd_cli_particle_option(const char *cmd, const char *opt, const char *val, void *dst)
{
    const pd_particle *p = pd_particle_find(val);
    if (!p) {
        fprintf(stderr, "polydep %s: unknown particle material '%s' for %s (Cu, Sn, Al, ...; or --density)\n", cmd, val,
                opt);
        return -1;
    }
    *(double *)dst = p->density_g_cm3;
    return 0;
}

/* ---- the option table (cli_args.h) ---- */

static int row_end(const pd_cli_opt *o)
{
    return o->kind == PD_CLI_NUMBER && !o->name && !o->dst;
}

/* The row of opts named by the len characters of opt, or NULL. */
static const pd_cli_opt *row_for(const pd_cli_opt *opts, const char *opt, size_t len)
{
    for (const pd_cli_opt *o = opts; !row_end(o); o++)
        if (o->name && strlen(o->name) == len && strncmp(o->name, opt, len) == 0) return o;
    return NULL;
}

/* "a, b or c" from a NULL-terminated list, into buf. */
static const char *choice_list(const char *const *choices, const char *sep, char *buf, size_t n)
{
    size_t len = 0;
    buf[0] = '\0';
    for (int i = 0; choices[i]; i++) {
        const char *glue = i == 0 ? "" : choices[i + 1] ? (sep ? sep : ", ") : (sep ? sep : " or ");
        int w = snprintf(buf + len, n - len, "%s%s", glue, choices[i]);
        if (w < 0 || (size_t)w >= n - len) break;
        len += (size_t)w;
    }
    return buf;
}

/* One value for row o: 0, or -1 with the message printed. */
static int take(const char *cmd, const pd_cli_opt *o, const char *opt, const char *val)
{
    int n;
    double x;
    char list[256];
    switch (o->kind) {
    case PD_CLI_NUMBER:
        return pd_cli_number(cmd, opt, val, o->lo, o->hi, o->dst);
    case PD_CLI_LIST:
        if ((n = pd_cli_number_list(cmd, opt, val, o->lo, o->hi, o->dst, o->max)) < 0) return -1;
        *o->count = n;
        return 0;
    case PD_CLI_TEXT:
        *(const char **)o->dst = val;
        return 0;
    case PD_CLI_CALL:
        return o->parse(cmd, opt, val, o->dst);
    case PD_CLI_FLAG:
        *(int *)o->dst = 1;
        return 0;
    case PD_CLI_INT: {
        char *end = NULL;
        x = strtod(val, &end);
        if (end == val || *end || !(x >= o->lo && x <= o->hi) || x != floor(x)) {
            fprintf(stderr, "polydep %s: %s must be a whole number %g..%g, got '%s'\n", cmd, opt, o->lo, o->hi, val);
            return -1;
        }
        *(int *)o->dst = (int)x;
        return 0;
    }
    case PD_CLI_CHOICE:
        for (int i = 0; o->choices[i]; i++)
            if (strcmp(o->choices[i], val) == 0) {
                *(int *)o->dst = i;
                return 0;
            }
        fprintf(stderr, "polydep %s: %s must be %s, got '%s'\n", cmd, opt,
                choice_list(o->choices, NULL, list, sizeof list), val);
        return -1;
    case PD_CLI_REPEAT:
        if (*o->count >= o->max) {
            fprintf(stderr, "polydep %s: %s is given more than %d times\n", cmd, opt, o->max);
            return -1;
        }
        ((const char **)o->dst)[(*o->count)++] = val;
        return 0;
    case PD_CLI_HEADING:
    case PD_CLI_ARGS:
        break;
    }
    return -1;
}

/* The ARGS row of opts, or NULL. */
static const pd_cli_opt *args_row(const pd_cli_opt *opts)
{
    for (const pd_cli_opt *o = opts; !row_end(o); o++)
        if (o->kind == PD_CLI_ARGS) return o;
    return NULL;
}

/* Operand arg for the ARGS row: 0, or 2 after a message. */
static int operand(const char *cmd, const pd_cli_opt *opts, char *arg)
{
    const pd_cli_opt *a = args_row(opts);
    if (!a) {
        fprintf(stderr, "polydep %s: unknown option '%s' (see polydep %s --help)\n", cmd, arg, cmd);
        return 2;
    }
    if (*a->count >= a->max) {
        fprintf(stderr, "polydep %s: takes at most %d operands\n", cmd, a->max);
        return 2;
    }
    ((char **)a->dst)[(*a->count)++] = arg;
    return 0;
}

int pd_cli_parse(const char *cmd, const pd_cli_opt *opts, int argc, char **argv)
{
    const pd_cli_opt *a = args_row(opts);
    if (a) *a->count = 0;
    for (int i = 1; i < argc; i++) {
        const char *opt = argv[i];
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) return -1;
        if (a && strcmp(opt, "--") == 0) {
            while (++i < argc)
                if (operand(cmd, opts, argv[i])) return 2;
            break;
        }
        if (a && (opt[0] != '-' || opt[1] == '\0')) {
            if (operand(cmd, opts, argv[i])) return 2;
            continue;
        }
        /* --name value, or --name=value */
        const char *eq = strncmp(opt, "--", 2) == 0 ? strchr(opt, '=') : NULL;
        size_t len = eq ? (size_t)(eq - opt) : strlen(opt);
        const pd_cli_opt *o = row_for(opts, opt, len);
        if (!o) {
            fprintf(stderr, "polydep %s: unknown option '%.*s' (see polydep %s --help)\n", cmd, (int)len, opt, cmd);
            return 2;
        }
        if (o->kind == PD_CLI_FLAG && eq) {
            fprintf(stderr, "polydep %s: %s takes no value, got '%s'\n", cmd, o->name, opt);
            return 2;
        }
        const char *val = o->kind == PD_CLI_FLAG ? NULL : eq ? eq + 1 : i + 1 < argc ? argv[++i] : NULL;
        if (o->kind != PD_CLI_FLAG && (!val || (eq && !*val))) {
            fprintf(stderr, "polydep %s: %s needs a value\n", cmd, o->name);
            return 2;
        }
        if (take(cmd, o, o->name, val)) return 2;
        if (o->count && o->kind != PD_CLI_LIST && o->kind != PD_CLI_REPEAT) *o->count = 1;
    }
    return 0;
}

/* help with its continuation lines (after each '\n') indented to column 30. */
static void put_help(FILE *out, const char *help)
{
    for (const char *c = help; *c; c++) {
        fputc(*c, out);
        if (*c == '\n' && c[1]) fprintf(out, "%30s", "");
    }
}

void pd_cli_usage(FILE *out, const char *synopsis, const pd_cli_opt *opts, const char *footer)
{
    fputs(synopsis, out);
    for (const pd_cli_opt *o = opts; !row_end(o); o++) {
        if (o->kind == PD_CLI_HEADING) {
            fprintf(out, "%s\n", o->help ? o->help : "");
        } else if (o->kind != PD_CLI_ARGS) {
            char head[128], list[128];
            const char *unit = o->unit;
            if (!unit && o->kind == PD_CLI_CHOICE) unit = choice_list(o->choices, "|", list, sizeof list);
            snprintf(head, sizeof head, "%s%s%s", o->name, unit ? " " : "", unit ? unit : "");
            fprintf(out, "  %-27s ", head);
            put_help(out, o->help ? o->help : "");
            fputc('\n', out);
        }
    }
    if (footer) fputs(footer, out);
}

int pd_cli_mesh_option(const char *cmd, const char *opt, const char *val, void *dst)
{
    if (pd_mesh_level_parse(val, dst) == PD_OK) return 0;
    fprintf(stderr, "polydep %s: %s must be coarse, standard or fine, got '%s'\n", cmd, opt, val);
    return -1;
}

int pd_cli_method_option(const char *cmd, const char *opt, const char *val, void *dst)
{
    if (pd_impact_method_parse(val, dst) == PD_OK) return 0;
    fprintf(stderr, "polydep %s: %s must be ale or erosion, got '%s'\n", cmd, opt, val);
    return -1;
}

/* ---- the shared rows (cli_args.h) ---- */

pd_cli_opt pd_cli_row_substrate(const char **dst)
{
    /* the help names the default; a row can only point at static text, so the two cases the subcommands have */
    const char *help = !*dst                      ? "material set (pa6, ...) or a material set's JSON file (required)"
                       : strcmp(*dst, "pa6") == 0 ? "material set (pa6, ...) or a material set's JSON file (pa6)"
                                                  : "material set (pa6, ...) or a material set's JSON file";
    return (pd_cli_opt){.name = "--substrate", .kind = PD_CLI_TEXT, .dst = dst, .unit = "ID|FILE", .help = help};
}

pd_cli_opt pd_cli_row_mesh(pd_mesh_level *dst)
{
    return (pd_cli_opt){.name = "--mesh",
                        .kind = PD_CLI_CALL,
                        .dst = dst,
                        .parse = pd_cli_mesh_option,
                        .unit = "coarse|standard|fine",
                        .help = "mesh fidelity level (standard)"};
}

pd_cli_opt pd_cli_row_method(pd_impact_method *dst)
{
    return (pd_cli_opt){.name = "--method",
                        .kind = PD_CLI_CALL,
                        .dst = dst,
                        .parse = pd_cli_method_option,
                        .unit = "ale|erosion",
                        .help = "ale (default): relaxed and remapped mesh, no deletion; erosion: the\nseed paper's "
                                "Lagrangian mesh with element deletion; part of the cache key"};
}

pd_cli_opt pd_cli_row_diameter_um(double *dst, int *count)
{
    return (pd_cli_opt){.name = "--diameter",
                        .kind = PD_CLI_NUMBER,
                        .dst = dst,
                        .lo = 1,
                        .hi = 200,
                        .count = count,
                        .unit = "UM",
                        .help = "particle diameter in um"};
}

/* ---- a powder (cli_args.h) ---- */

void pd_cli_powder_init(pd_cli_powder *pa)
{
    memset(pa, 0, sizeof *pa);
    pa->d50_um = pa->gsd = NAN;
}

int pd_cli_powder_option(const char *cmd, const char *opt, const char *val, void *dst)
{
    pd_cli_powder *pa = dst;
    pd_error e;
    if (strcmp(opt, "--powder") == 0) {
        if (pd_psd_paper_powder(val, &pa->psd, &pa->rho_kg_m3, &pa->fit_info, &e)) {
            fprintf(stderr, "polydep %s: %s\n", cmd, e.msg);
            return -1;
        }
        pa->powder = val;
        return 0;
    }
    double q[3];
    if (pd_cli_number_list(cmd, opt, val, 0.01, 2000, q, 3) != 3) {
        fprintf(stderr, "polydep %s: %s takes three diameters D10,D50,D90 in um\n", cmd, opt);
        return -1;
    }
    if (pd_psd_from_d10_d50_d90(q[0] * 1e-6, q[1] * 1e-6, q[2] * 1e-6, &pa->psd, &pa->fit_info, &e)) {
        fprintf(stderr, "polydep %s: %s\n", cmd, e.msg);
        return -1;
    }
    pa->powder = "custom";
    return 0;
}

int pd_cli_powder_finish(const char *cmd, pd_cli_powder *pa)
{
    pd_error e;
    if (isnan(pa->d50_um)) return 0;
    if (isnan(pa->gsd)) {
        fprintf(stderr, "polydep %s: --d50 needs --gsd\n", cmd);
        return 2;
    }
    if (pd_psd_from_median_gsd(pa->d50_um * 1e-6, pa->gsd, &pa->psd, &e)) {
        fprintf(stderr, "polydep %s: %s\n", cmd, e.msg);
        return 2;
    }
    pa->powder = "custom";
    return 0;
}
