/* cli_args.h — small helpers shared by the polydep subcommands: numbers with ranges, the process
 * (spray settings -> nozzle input) options, and printing a cJSON document. */
#ifndef PD_CLI_ARGS_H
#define PD_CLI_ARGS_H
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

/* Usage lines for the process options. */
extern const char pd_cli_process_usage[];

/* Add the nozzle's gas-flow summary and its settings to obj. */
void pd_cli_nozzle_json(cJSON *obj, const pd_nozzle_input *in, const pd_nozzle_result *r);

/* Append the sentences of the warning bits to a cJSON array (str: flag -> sentence). */
void pd_cli_warnings_json(cJSON *arr, unsigned flags, int count, const char *(*str)(unsigned));

/* Print json (formatted) to stdout and free it; 0 on success, 1 if it could not be printed. */
int pd_cli_print_json(cJSON *json);

/* Seconds on the monotonic clock. */
double pd_cli_monotonic_s(void);

/* An option that takes a value: 0 when opt is one of known or of also (NULL-terminated lists; also may be
 * NULL) and val is there; else 2 after saying on stderr "unknown option" or "needs a value". */
int pd_cli_option_value(const char *cmd, const char *opt, const char *val, const char *const *known,
                        const char *const *also);
/* The options pd_cli_process_option takes (NULL-terminated). */
extern const char *const pd_cli_process_options[];

#endif
