/* polydep.c — the command-line tool over the solver library: one subcommand per operation. */
#include <stdio.h>
#include <string.h>
#include "commands.h"
#include "polydep/version.h"

typedef int (*pd_cmd_fn)(int argc, char **argv);

typedef struct {
    const char *name;
    pd_cmd_fn fn;
    const char *summary;
} pd_cmd;

int pd_cmd_version(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    printf("%s %s (solver %s)\n", PD_NAME, PD_VERSION, PD_SOLVER_MODEL_VERSION);
    return 0;
}

static const pd_cmd commands[] = {
    {"version", pd_cmd_version, "print the version and the solver model version"},
    {"nozzle", pd_cmd_nozzle, "impact velocity per particle size from the spray settings (JSON)"},
    {"coverage", pd_cmd_coverage, "deposition probability, PSD fractions and area coverage (JSON)"},
    {"impact", pd_cmd_impact, "one particle impact on a substrate: eta, rebound, crater (JSON)"},
    {"map", pd_cmd_map, "solve a grid, or one shard of it (--shard i/N), into a SQLite file"},
    {"merge", pd_cmd_merge, "merge shard files into one cache database (idempotent)"},
    {"stress-strain", pd_cmd_stress_strain, "TNM material point: uniaxial stress-strain curve as CSV"},
    {"calibrate", pd_cmd_calibrate, "fit TNM parameters to stress-strain curves, write a material set"},
    {"critical-velocity", pd_cmd_critical_velocity,
     "velocity (and inlet pressure) at which eta reaches the threshold; window"},
    {"eta-interval", pd_cmd_eta_interval,
     "eta at one point with its interval (finer mesh, material ensemble) and verdict"},
};

static void usage(FILE *out)
{
    fprintf(out, "usage: polydep COMMAND [OPTIONS]\ncommands:\n");
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(out, "  %-18s %s\n", commands[i].name, commands[i].summary);
    fprintf(out, "Run 'polydep COMMAND --help' for a command's options.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        usage(stdout);
        return 0;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (strcmp(argv[1], commands[i].name) == 0) return commands[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "polydep: unknown command '%s'\n", argv[1]);
    usage(stderr);
    return 2;
}
