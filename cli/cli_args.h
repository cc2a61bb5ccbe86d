/* cli_args.h — small helpers shared by the polydep subcommands: numbers with ranges, the process
 * (spray settings -> nozzle input) options, and printing a cJSON document. */
#ifndef PD_CLI_ARGS_H
#define PD_CLI_ARGS_H
#include <stdio.h>
#include <cjson/cJSON.h>
#include "polydep/nozzle.h"

/* Parse val as a finite number in [lo, hi]; on failure print "polydep CMD: --opt ..." and return -1. */
int pd_cli_number(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out);

/* Parse a comma-separated list of up to max numbers in [lo, hi]; returns the count or -1. */
int pd_cli_number_list(const char *cmd, const char *opt, const char *val, double lo, double hi, double *out, int max);

/* If opt is a process option (--gas, --pressure-mpa, --temperature-c, --nozzle, --standoff-mm,
 * --ambient-kpa, --throat-mm, --exit-mm, --divergent-mm, --injection-m-s), apply val to in and
 * return 1; return 0 if it is not one, -1 on a bad value (message printed). */
int pd_cli_process_option(const char *cmd, const char *opt, const char *val, pd_nozzle_input *in);

/* If opt is --density G_CM3 or --material ID (a particle preset: Cu, Sn, ...), set *density_g_cm3 and return
 * 1; 0 if it is neither; -1 on a bad value (message printed). */
int pd_cli_particle_option(const char *cmd, const char *opt, const char *val, double *density_g_cm3);

/* Usage lines for the process options, and for the particle options (--density, --material). */
extern const char pd_cli_process_usage[];
extern const char pd_cli_particle_usage[];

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

/* ---- one option table per subcommand ----
 *
 * A subcommand describes its options as a table, one row an option: its name, its kind, where the value goes,
 * the accepted range, the unit (the placeholder of its value in the usage) and a help text. pd_cli_parse
 * walks argv against the table and pd_cli_usage prints the usage from the same rows, so an option and its
 * help cannot drift apart. Messages, on stderr: "polydep CMD: unknown option '--x' (see polydep CMD --help)",
 * "polydep CMD: --x needs a value", and the range messages of pd_cli_number. */
typedef enum pd_cli_kind {
    PD_CLI_NUMBER,   /* double *dst, a number in [lo, hi] (both infinite: any finite number) */
    PD_CLI_LIST,     /* double dst[max], comma-separated numbers in [lo, hi]; int *count gets how many */
    PD_CLI_TEXT,     /* const char **dst, the value as given */
    PD_CLI_CALL,     /* parse(cmd, opt, val, dst): 0, or -1 with its message printed */
    PD_CLI_PROCESS,  /* the process options (pd_cli_process_option) into pd_nozzle_input *dst; no name */
    PD_CLI_PARTICLE, /* --density G_CM3 or --material ID (pd_cli_particle_option) into double *dst; no name */
    PD_CLI_FLAG,     /* int *dst set to 1; takes no value */
    PD_CLI_INT,      /* int *dst, a whole number in [lo, hi] */
    PD_CLI_CHOICE,   /* int *dst, the index of the value in choices (NULL-terminated) */
    PD_CLI_REPEAT,   /* const char *dst[max], one value per time the option is given; int *count gets how many */
    PD_CLI_HEADING,  /* no option: help is a line of the usage (a heading over the rows below it) */
    PD_CLI_ARGS,     /* char *dst[max] (pointers into argv), the operands (arguments not starting with '-'); no name */
} pd_cli_kind;

typedef struct pd_cli_opt {
    const char *name; /* "--diameter" (NULL for the PROCESS, PARTICLE, HEADING and ARGS rows) */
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

#endif
