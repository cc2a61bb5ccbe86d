/* cli_args.h — small helpers shared by the polydep subcommands: numbers with ranges, the process
 * (spray settings -> nozzle input) options, and printing a cJSON document. */
#ifndef PD_CLI_ARGS_H
#define PD_CLI_ARGS_H
#include <stdio.h>
#include <cjson/cJSON.h>
#include "polydep/impact.h"
#include "polydep/nozzle.h"
#include "polydep/psd.h"

/* Parse val as a finite number in [lo, hi]; on failure print "polydep CMD: --opt ..." and return -1. */
int pd_cli_number(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out);

/* Parse a comma-separated list of up to max numbers in [lo, hi]; returns the count or -1. */
int pd_cli_number_list(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out, int max);

/* A PD_CLI_CALL parser for the process options (--gas, --pressure-mpa, --temperature-c, --nozzle,
 * --standoff-mm, --ambient-kpa, --throat-mm, --exit-mm, --divergent-mm, --injection-m-s, by opt) into
 * pd_nozzle_input *dst: 0, or -1 with the message printed. The rows are PD_CLI_PROCESS_ROWS below. */
int pd_cli_process_option(const char *cmd, const char *opt, const char *val, void *dst);

/* A PD_CLI_CALL parser for --material ID (a particle preset: Cu, Sn, ...) into its density, double *dst in
 * g/cm3: 0, or -1 with the message printed. */
int pd_cli_particle_option(const char *cmd, const char *opt, const char *val, void *dst);

/* Add the nozzle's gas-flow summary and its settings to obj. */
void pd_cli_nozzle_json(cJSON *obj, const pd_nozzle_input *in, const pd_nozzle_result *r);

/* Append the sentences of the warning bits to a cJSON array (str: flag -> sentence). */
void pd_cli_warnings_json(cJSON *arr, unsigned flags, int count, const char *(*str)(unsigned));

/* Print json (formatted) to stdout and free it; 0 on success, 1 if it could not be printed. */
int pd_cli_print_json(cJSON *json);

/* Seconds on the monotonic clock. */
double pd_cli_monotonic_s(void);

/* A PD_CLI_CALL parser for --mesh coarse|standard|fine into pd_mesh_level *dst. */
int pd_cli_mesh_option(const char *cmd, const char *opt, const char *val, void *dst);

/* A PD_CLI_CALL parser for --method ale|erosion into pd_impact_method *dst. */
int pd_cli_method_option(const char *cmd, const char *opt, const char *val, void *dst);

/* ---- one option table per subcommand ----
 *
 * A subcommand describes its options as a table, one row an option: its name, its kind, where the value goes,
 * the accepted range, the unit (the placeholder of its value in the usage) and a help text. pd_cli_parse
 * walks argv against the table and pd_cli_usage prints the usage from the same rows, so an option and its
 * help cannot drift apart. An option that takes a value takes it as the next argument or after '='
 * (`--x 1` and `--x=1` are the same; `--x=` is a missing value). Messages, on stderr: "polydep CMD: unknown
 * option '--x' (see polydep CMD --help)", "polydep CMD: --x needs a value", "polydep CMD: --flag takes no
 * value, got '--flag=v'", and the range messages of pd_cli_number. An option given by more than one
 * subcommand is one row definition below (pd_cli_row_*, PD_CLI_*_ROWS), so it reads the same everywhere. */
typedef enum pd_cli_kind {
    PD_CLI_NUMBER,  /* double *dst, a number in [lo, hi] (both infinite: any finite number) */
    PD_CLI_LIST,    /* double dst[max], comma-separated numbers in [lo, hi]; int *count gets how many */
    PD_CLI_TEXT,    /* const char **dst, the value as given */
    PD_CLI_CALL,    /* parse(cmd, opt, val, dst): 0, or -1 with its message printed */
    PD_CLI_FLAG,    /* int *dst set to 1; takes no value */
    PD_CLI_INT,     /* int *dst, a whole number in [lo, hi] */
    PD_CLI_CHOICE,  /* int *dst, the index of the value in choices (NULL-terminated) */
    PD_CLI_REPEAT,  /* const char *dst[max], one value per time the option is given; int *count gets how many */
    PD_CLI_HEADING, /* no option: help is a line of the usage (a heading over the rows below it) */
    PD_CLI_ARGS,    /* char *dst[max] (pointers into argv), the operands (arguments not starting with '-'); no name */
} pd_cli_kind;

typedef struct pd_cli_opt {
    const char *name; /* "--diameter" (NULL for the HEADING and ARGS rows) */
    pd_cli_kind kind;
    void *dst;
    double lo, hi; /* NUMBER, LIST, INT */
    int max;       /* LIST, REPEAT, ARGS */
    int *count;    /* LIST, REPEAT, ARGS: how many; others (optional): 1 once given */
    int (*parse)(const char *cmd, const char *opt, const char *val, void *dst); /* CALL */
    const char *const *choices;                                                 /* CHOICE */
    const char *unit; /* the value's placeholder in the usage: "UM[,UM...]", "G_CM3"; CHOICE: the choices */
    const char *help; /* one line (or more, split by \n); the default in parentheses; ARGS: NULL (the synopsis names the
                         operands) */
} pd_cli_opt;

/* Parse argv[1..argc-1] against opts (ended by a row whose kind is PD_CLI_NUMBER and whose name and dst are
 * NULL: {0}). -1 when --help or -h was asked (the caller prints the usage and exits 0), 0 when every option
 * parsed, 2 (the exit status) after a message on stderr. An argument not starting with '-' is an operand
 * for the ARGS row ("unknown option" without one; "takes at most MAX" past max); a REPEAT option given more
 * than max times: "--x is given more than MAX times"; after "--" every argument
 * is an operand. Other messages: "--x must be a whole number LO..HI, got 'v'", "--x must be a, b or c, got
 * 'v'". */
int pd_cli_parse(const char *cmd, const pd_cli_opt *opts, int argc, char **argv);

/* The usage: synopsis (whole lines), one line per row ("  --name UNIT" padded to 30 columns, then the help;
 * the groups' own lines; a CHOICE row without a unit shows its choices as a|b|c; each '\n' in a help text
 * continues it on a line indented to column 30; no line for ARGS), then footer (may be NULL). */
void pd_cli_usage(FILE *out, const char *synopsis, const pd_cli_opt *opts, const char *footer);

/* ---- the rows that more than one subcommand has ---- */

/* --substrate ID|FILE into const char **dst: a material set or its file; the help names *dst as the
 * default (required when *dst is NULL). */
pd_cli_opt pd_cli_row_substrate(const char **dst);
/* --mesh coarse|standard|fine into pd_mesh_level *dst (standard). */
pd_cli_opt pd_cli_row_mesh(pd_mesh_level *dst);
/* --method ale|erosion into pd_impact_method *dst (ale). */
pd_cli_opt pd_cli_row_method(pd_impact_method *dst);
/* --diameter UM, one particle diameter in um (1..200), into double *dst; *count (may be NULL) 1 once given. */
pd_cli_opt pd_cli_row_diameter_um(double *dst, int *count);

/* The particle rows, --density G_CM3 (0.1..30) and --material ID (a preset's density), both into double
 * *density_g_cm3. */
#define PD_CLI_PARTICLE_ROWS(density_g_cm3)                                                                            \
    {.name = "--density",                                                                                              \
     .kind = PD_CLI_NUMBER,                                                                                            \
     .dst = (density_g_cm3),                                                                                           \
     .lo = 0.1,                                                                                                        \
     .hi = 30,                                                                                                         \
     .unit = "G_CM3",                                                                                                  \
     .help = "particle density"},                                                                                      \
    {                                                                                                                  \
        .name = "--material", .kind = PD_CLI_CALL, .dst = (density_g_cm3), .parse = pd_cli_particle_option,            \
        .unit = "ID", .help = "a particle preset in place of the density (Cu, Sn, Al, ...)"                            \
    }

/* A powder's size distribution from the rows PD_CLI_POWDER_ROWS: --powder (the paper's Table 1, with its density),
 * --psd D10,D50,D90, or --d50 with --gsd (log-normal by mass), the last of --powder and --psd given, and --d50
 * with --gsd over both (pd_cli_powder_finish). */
typedef struct pd_cli_powder {
    pd_psd psd;               /* the distribution by mass, once given */
    pd_psd_fit_info fit_info; /* of --psd and --powder (their fit to a log-normal) */
    double rho_kg_m3;         /* the --powder's density; 0 without --powder */
    double d50_um, gsd;       /* --d50 and --gsd as given (NaN: not given) */
    const char *powder;       /* the Table 1 name, "custom" (--psd, --d50), or NULL while none is given */
} pd_cli_powder;

/* Nothing given yet: no powder, d50_um and gsd NaN. */
void pd_cli_powder_init(pd_cli_powder *pa);

/* A PD_CLI_CALL parser for --powder ID and --psd D10,D50,D90 (um) into pd_cli_powder *dst: 0, or -1 with the
 * message printed. */
int pd_cli_powder_option(const char *cmd, const char *opt, const char *val, void *dst);

/* After pd_cli_parse: --d50 with --gsd into pa->psd ("custom"). 0, or 2 after a message (--d50 without --gsd,
 * or a distribution psd.h refuses). */
int pd_cli_powder_finish(const char *cmd, pd_cli_powder *pa);

/* The powder rows into pd_cli_powder *pa (pd_cli_powder_init first). */
#define PD_CLI_POWDER_ROWS(pa)                                                                                         \
    {.name = "--powder",                                                                                               \
     .kind = PD_CLI_CALL,                                                                                              \
     .dst = (pa),                                                                                                      \
     .parse = pd_cli_powder_option,                                                                                    \
     .unit = "Sn|Cu",                                                                                                  \
     .help = "the paper's Table 1 powder (size distribution and density)"},                                            \
        {.name = "--psd",                                                                                              \
         .kind = PD_CLI_CALL,                                                                                          \
         .dst = (pa),                                                                                                  \
         .parse = pd_cli_powder_option,                                                                                \
         .unit = "D10,D50,D90",                                                                                        \
         .help = "size distribution by mass, um"},                                                                     \
        {.name = "--d50",                                                                                              \
         .kind = PD_CLI_NUMBER,                                                                                        \
         .dst = &(pa)->d50_um,                                                                                         \
         .lo = 0.01,                                                                                                   \
         .hi = 2000,                                                                                                   \
         .unit = "UM",                                                                                                 \
         .help = "log-normal by mass from the median, um (with --gsd)"},                                               \
    {                                                                                                                  \
        .name = "--gsd", .kind = PD_CLI_NUMBER, .dst = &(pa)->gsd, .lo = 1, .hi = 19, .unit = "G",                     \
        .help = "and the geometric standard deviation"                                                                 \
    }

/* One process row: NAME UNIT, help, into pd_nozzle_input *in; *given (may be NULL) 1 once any is given. */
#define PD_CLI_PROCESS_ROW(name_, unit_, help_, in, given)                                                             \
    {                                                                                                                  \
        .name = name_, .kind = PD_CLI_CALL, .dst = (in), .count = (given), .parse = pd_cli_process_option,             \
        .unit = unit_, .help = help_                                                                                   \
    }

/* The process options (the spray settings, nozzle.h) as rows into pd_nozzle_input *in (set to
 * pd_nozzle_input_default first); *given (int, may be NULL) becomes 1 once any of them is given. */
#define PD_CLI_PROCESS_ROWS(in, given)                                                                                 \
    PD_CLI_PROCESS_ROW("--gas", "air|nitrogen|helium", "process gas (air)", in, given),                                \
        PD_CLI_PROCESS_ROW("--pressure-mpa", "P", "inlet pressure, absolute, MPa (0.7)", in, given),                   \
        PD_CLI_PROCESS_ROW("--temperature-c", "T", "inlet gas temperature, C (25)", in, given),                        \
        PD_CLI_PROCESS_ROW("--nozzle", "NAME", "generic-low-pressure | generic-high-pressure (generic presets)", in,   \
                           given),                                                                                     \
        PD_CLI_PROCESS_ROW("--throat-mm", "D", "custom conical nozzle instead of a preset: throat diameter", in,       \
                           given),                                                                                     \
        PD_CLI_PROCESS_ROW("--exit-mm", "D", "custom nozzle: exit diameter", in, given),                               \
        PD_CLI_PROCESS_ROW("--divergent-mm", "L", "custom nozzle: length of the divergent part", in, given),           \
        PD_CLI_PROCESS_ROW("--standoff-mm", "S", "nozzle exit to substrate (30)", in, given),                          \
        PD_CLI_PROCESS_ROW("--ambient-kpa", "P", "ambient pressure (101.325)", in, given),                             \
        PD_CLI_PROCESS_ROW("--injection-m-s", "V", "particle speed at the throat (30)", in, given)

#endif
