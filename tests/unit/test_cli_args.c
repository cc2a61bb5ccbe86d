/* test_cli_args.c — the subcommands' option table (cli/cli_args.h): pd_cli_parse takes each kind of row,
 * refuses an unknown option, a missing value and a value out of range with exit status 2, answers --help
 * with -1, takes `--x=v` as `--x v` and refuses `--x=`, `--flag=v` and an unknown `--y=v`, and pd_cli_usage
 * prints the same rows as the usage, every row of the shared definitions (process, particle, substrate, mesh,
 * method, diameter) among them. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "cli_args.h"
#include "harness.h"
#include "polydep/impact.h"

typedef struct opts_fixture {
    double speed_m_s, sizes_um[4], density_g_cm3;
    int n_sizes, process_given;
    const char *name;
    pd_mesh_level mesh;
    pd_nozzle_input in;
} opts_fixture;

static int parse(opts_fixture *f, int argc, char **argv)
{
    const pd_cli_opt opts[] = {
        {.name = "--speed",
         .kind = PD_CLI_NUMBER,
         .dst = &f->speed_m_s,
         .lo = 10,
         .hi = 100,
         .unit = "M_S",
         .help = "how fast (50)"},
        {.name = "--sizes",
         .kind = PD_CLI_LIST,
         .dst = f->sizes_um,
         .lo = 1,
         .hi = 9,
         .max = 4,
         .count = &f->n_sizes,
         .unit = "UM[,UM...]",
         .help = "sizes"},
        {.name = "--name", .kind = PD_CLI_TEXT, .dst = &f->name, .unit = "ID", .help = "a name"},
        {.name = "--mesh",
         .kind = PD_CLI_CALL,
         .dst = &f->mesh,
         .parse = pd_cli_mesh_option,
         .unit = "LEVEL",
         .help = "coarse, standard or fine"},
        PD_CLI_PARTICLE_ROWS(&f->density_g_cm3),
        PD_CLI_PROCESS_ROWS(&f->in, &f->process_given),
        {0},
    };
    return pd_cli_parse("test", opts, argc, argv);
}

/* pd_cli_usage's text in a malloc'd string (its length in *len, may be NULL); NULL if no memory stream. */
static char *usage_text(const char *synopsis, const pd_cli_opt *opts, const char *footer, size_t *len)
{
    char *text = NULL;
    size_t n = 0;
    FILE *out = open_memstream(&text, &n);
    if (!out) return NULL;
    pd_cli_usage(out, synopsis, opts, footer);
    fclose(out);
    if (len) *len = n;
    return text;
}

static void fixture(opts_fixture *f)
{
    memset(f, 0, sizeof *f);
    f->speed_m_s = 50;
    f->density_g_cm3 = NAN;
    f->mesh = PD_MESH_STANDARD;
    pd_nozzle_input_default(&f->in);
}

PD_TEST(cli_args, every_kind_of_row_takes_its_value)
{
    opts_fixture f;
    fixture(&f);
    char *argv[] = {"test",   "--speed", "20",         "--sizes", "1,2.5,9",        "--name", "pa6",
                    "--mesh", "coarse",  "--material", "Cu",      "--pressure-mpa", "3",      NULL};
    PD_EXPECT_INT(parse(&f, 13, argv), 0, "parse");
    PD_EXPECT(f.speed_m_s == 20 && f.n_sizes == 3 && f.sizes_um[1] == 2.5 && f.sizes_um[2] == 9, "numbers: %g, %d",
              f.speed_m_s, f.n_sizes);
    PD_EXPECT(f.name && !strcmp(f.name, "pa6") && f.mesh == PD_MESH_COARSE, "text and mesh");
    PD_EXPECT_NEAR(f.density_g_cm3, 8.96, 1e-12, "--material Cu is copper's density (g/cm3)");
    PD_EXPECT_NEAR(f.in.p0_pa, 3e6, 1e-6, "--pressure-mpa 3 is 3 MPa in Pa");
    PD_EXPECT_INT(f.process_given, 1, "a process option marks the group given");
    fixture(&f);
    PD_EXPECT(parse(&f, 3, argv) == 0 && f.process_given == 0, "--speed alone leaves the group not given");
}

PD_TEST(cli_args, refusals_exit_2_and_help_is_minus_1)
{
    struct {
        int argc;
        char *argv[4];
        int want;
        const char *what;
    } cases[] = {
        {2, {"test", "--no-such-option"}, 2, "an unknown option"},
        {2, {"test", "--speed"}, 2, "a missing value"},
        {3, {"test", "--speed", "101"}, 2, "a number above the range"},
        {3, {"test", "--speed", "20x"}, 2, "not a number"},
        {3, {"test", "--sizes", "1,2,3,4,5"}, 2, "a list longer than max"},
        {3, {"test", "--mesh", "huge"}, 2, "a mesh level that does not exist"},
        {3, {"test", "--material", "Unobtainium"}, 2, "an unknown particle preset"},
        {3, {"test", "--gas", "xenon"}, 2, "an unknown gas"},
        {2, {"test", "--help"}, -1, "--help"},
        {4, {"test", "--speed", "20", "-h"}, -1, "-h after an option"},
        {1, {"test"}, 0, "no option at all"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        opts_fixture f;
        fixture(&f);
        int got = parse(&f, cases[i].argc, cases[i].argv);
        PD_EXPECT(got == cases[i].want, "%s: expected %d, got %d", cases[i].what, cases[i].want, got);
    }
}

PD_TEST(cli_args, usage_is_made_from_the_table)
{
    double x = 0;
    int n = 0;
    const pd_cli_opt opts[] = {
        {.name = "--diameter",
         .kind = PD_CLI_LIST,
         .dst = &x,
         .max = 1,
         .count = &n,
         .unit = "UM[,UM...]",
         .help = "particle diameters in um (30)"},
        PD_CLI_PARTICLE_ROWS(&x),
        {0},
    };
    size_t len = 0;
    char *text = usage_text("usage: polydep test\n", opts, "end\n", &len);
    PD_EXPECT(text != NULL, "the usage in memory");
    int ok = !strncmp(text, "usage: polydep test\n  --diameter UM[,UM...]       particle diameters in um (30)\n", 78) &&
             strstr(text, "\n  --density G_CM3             particle density\n  --material ID ") && len > 4 &&
             !strcmp(text + len - 4, "end\n");
    PD_EXPECT(ok, "usage: synopsis, the rows in order, padded to column 30, the footer; got:\n%s", text);
    free(text);
}

/* The kinds without a plain value: a flag, a whole number, a choice, the operands, and "given" counts. */
typedef struct more_fixture {
    int quiet, threads, method, n_files, threads_given, n_notes;
    char *files[2];
    const char *notes[2];
    double any;
} more_fixture;

static const char *const methods[] = {"ale", "erosion", NULL};

static int parse_more(more_fixture *f, int argc, char **argv)
{
    memset(f, 0, sizeof *f);
    f->threads = 1;
    const pd_cli_opt opts[] = {
        {.name = "--quiet", .kind = PD_CLI_FLAG, .dst = &f->quiet, .help = "no progress"},
        {.name = "--threads",
         .kind = PD_CLI_INT,
         .dst = &f->threads,
         .lo = 1,
         .hi = 16,
         .count = &f->threads_given,
         .unit = "N",
         .help = "threads (1)"},
        {.name = "--method", .kind = PD_CLI_CHOICE, .dst = &f->method, .choices = methods, .help = "how"},
        {.name = "--any", .kind = PD_CLI_NUMBER, .dst = &f->any, .lo = -HUGE_VAL, .hi = HUGE_VAL, .help = "x"},
        {.name = "--note", .kind = PD_CLI_REPEAT, .dst = f->notes, .max = 2, .count = &f->n_notes, .help = "a note"},
        {.kind = PD_CLI_ARGS, .dst = f->files, .max = 2, .count = &f->n_files},
        {0},
    };
    return pd_cli_parse("test", opts, argc, argv);
}

PD_TEST(cli_args, flags_whole_numbers_choices_and_operands)
{
    more_fixture f;
    char *ok[] = {"test", "a.db", "--quiet", "--threads", "4", "--method", "erosion", "--any", "-3e5", "b.db", NULL};
    PD_EXPECT_INT(parse_more(&f, 10, ok), 0, "parse");
    PD_EXPECT(f.quiet == 1 && f.threads == 4 && f.threads_given == 1 && f.method == 1 && f.any == -3e5,
              "quiet %d threads %d (given %d) method %d any %g", f.quiet, f.threads, f.threads_given, f.method, f.any);
    PD_EXPECT(f.n_files == 2 && !strcmp(f.files[0], "a.db") && !strcmp(f.files[1], "b.db"), "operands: %d", f.n_files);
    char *notes[] = {"test", "--note", "a=1", "--quiet", "--note", "b=2", NULL};
    PD_EXPECT(parse_more(&f, 6, notes) == 0 && f.n_notes == 2 && !strcmp(f.notes[0], "a=1") &&
                  !strcmp(f.notes[1], "b=2"),
              "a repeated option keeps each value in order: %d", f.n_notes);
    char *dashdash[] = {"test", "--", "--quiet", NULL};
    PD_EXPECT(parse_more(&f, 3, dashdash) == 0 && f.n_files == 1 && !f.quiet, "after -- an operand: %d, quiet %d",
              f.n_files, f.quiet);
    char *none[] = {"test", NULL};
    PD_EXPECT(parse_more(&f, 1, none) == 0 && f.threads == 1 && f.threads_given == 0 && f.quiet == 0,
              "defaults stay when not given");
    struct {
        int argc;
        char *argv[8];
        const char *what;
    } bad[] = {
        {3, {"test", "--threads", "2.5"}, "a fraction for a whole number"},
        {3, {"test", "--threads", "17"}, "a whole number above the range"},
        {3, {"test", "--method", "euler"}, "a choice not in the list"},
        {3, {"test", "--any", "inf"}, "an infinite number"},
        {4, {"test", "a", "b", "c"}, "more operands than max"},
        {7, {"test", "--note", "a", "--note", "b", "--note", "c"}, "a repeated option more often than max"},
        {3, {"test", "--quiet", "--threads"}, "a flag, then a missing value"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        PD_EXPECT(parse_more(&f, bad[i].argc, bad[i].argv) == 2, "%s: exit 2", bad[i].what);
    opts_fixture g;
    fixture(&g);
    char *stray[] = {"test", "stray", NULL};
    PD_EXPECT(parse(&g, 2, stray) == 2, "an operand where the table has no ARGS row is an unknown option");
}

PD_TEST(cli_args, usage_shows_choices_and_indents_continued_help)
{
    int m = 0, q = 0;
    const pd_cli_opt opts[] = {
        {.name = "--method", .kind = PD_CLI_CHOICE, .dst = &m, .choices = methods, .help = "one\ntwo"},
        {.kind = PD_CLI_HEADING, .help = "output:"},
        {.name = "--quiet", .kind = PD_CLI_FLAG, .dst = &q, .help = "no progress bar"},
        {0},
    };
    char *text = usage_text("", opts, NULL, NULL);
    PD_EXPECT(text != NULL, "the usage in memory");
    const char *want = "  --method ale|erosion        one\n"
                       "                              two\n"
                       "output:\n"
                       "  --quiet                     no progress bar\n";
    PD_EXPECT(!strcmp(text, want), "got:\n%s\nwant:\n%s", text, want);
    free(text);
}

/* Parse argv into a fresh fixture of each table: the return of parse (opts_fixture) and parse_more. */
static int parse_both(opts_fixture *f, more_fixture *g, int argc, char **argv, int *more)
{
    fixture(f);
    *more = parse_more(g, argc, argv);
    return parse(f, argc, argv);
}

PD_TEST(cli_args, name_equals_value_is_the_same_as_name_space_value)
{
    /* each row kind with a value, once as "--x v" and once as "--x=v" */
    static const char *const pairs[][2] = {
        {"--speed", "20"},    {"--sizes", "1,2.5"}, {"--name", "pa6"},       {"--mesh", "coarse"},
        {"--material", "Cu"}, {"--density", "7.5"}, {"--gas", "helium"},     {"--pressure-mpa", "3"},
        {"--throat-mm", "2"}, {"--threads", "4"},   {"--method", "erosion"}, {"--any", "-3e5"},
        {"--note", "a=1"},
    };
    for (size_t i = 0; i < sizeof pairs / sizeof pairs[0]; i++) {
        char joined[64];
        snprintf(joined, sizeof joined, "%s=%s", pairs[i][0], pairs[i][1]);
        char *spaced[] = {"test", (char *)pairs[i][0], (char *)pairs[i][1], NULL}, *eq[] = {"test", joined, NULL};
        opts_fixture a, b;
        more_fixture ma, mb;
        int more_a, more_b;
        int ra = parse_both(&a, &ma, 3, spaced, &more_a), rb = parse_both(&b, &mb, 2, eq, &more_b);
        PD_EXPECT(ra == rb && more_a == more_b, "%s: '%s %s' gives %d/%d, '%s' %d/%d", pairs[i][0], pairs[i][0],
                  pairs[i][1], ra, more_a, joined, rb, more_b);
        PD_EXPECT(ra == 0 || more_a == 0, "%s: one of the tables takes it", pairs[i][0]);
        /* the same values: compare field by field (the TEXT and REPEAT rows point into different argv) */
        int same = a.speed_m_s == b.speed_m_s && a.n_sizes == b.n_sizes &&
                   !memcmp(a.sizes_um, b.sizes_um, sizeof a.sizes_um) && a.mesh == b.mesh &&
                   (a.density_g_cm3 == b.density_g_cm3 || (isnan(a.density_g_cm3) && isnan(b.density_g_cm3))) &&
                   a.process_given == b.process_given && a.in.gas == b.in.gas && a.in.p0_pa == b.in.p0_pa &&
                   a.in.geometry.throat_d_m == b.in.geometry.throat_d_m &&
                   !strcmp(a.in.geometry.name, b.in.geometry.name) && !a.name == !b.name &&
                   (!a.name || !strcmp(a.name, b.name)) && ma.threads == mb.threads &&
                   ma.threads_given == mb.threads_given && ma.method == mb.method && ma.any == mb.any &&
                   ma.n_notes == mb.n_notes && (ma.n_notes == 0 || !strcmp(ma.notes[0], mb.notes[0]));
        PD_EXPECT(same, "%s: '%s' parses to what '%s %s' does", pairs[i][0], joined, pairs[i][0], pairs[i][1]);
    }
    /* and it did set something: the joined forms against the values themselves */
    opts_fixture f;
    more_fixture m;
    int mr;
    char *eqs[] = {"test", "--speed=20", "--material=Cu", "--pressure-mpa=3", "--name=a=b", NULL};
    PD_EXPECT_INT(parse_both(&f, &m, 5, eqs, &mr), 0, "the joined forms together");
    PD_EXPECT(f.speed_m_s == 20 && fabs(f.density_g_cm3 - 8.96) < 1e-12 && fabs(f.in.p0_pa - 3e6) < 1e-6 &&
                  !strcmp(f.name, "a=b"),
              "--speed=20 -> %g, --material=Cu -> %g, --pressure-mpa=3 -> %g Pa, --name=a=b -> %s", f.speed_m_s,
              f.density_g_cm3, f.in.p0_pa, f.name ? f.name : "(none)");
}

PD_TEST(cli_args, name_equals_refusals)
{
    struct {
        char *arg;
        const char *what;
    } cases[] = {
        {"--speed=", "an empty value for a number"},
        {"--name=", "an empty value for a text"},
        {"--gas=", "an empty value for a process option"},
        {"--no-such-option=1", "an unknown option with a value"},
        {"--spee=20", "a prefix of an option is not the option"},
        {"--speed=20=", "a number with a trailing '='"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        opts_fixture f;
        fixture(&f);
        char *argv[] = {"test", cases[i].arg, NULL};
        PD_EXPECT(parse(&f, 2, argv) == 2, "%s ('%s'): exit 2", cases[i].what, cases[i].arg);
    }
    more_fixture m;
    char *flag[] = {"test", "--quiet=1", NULL}, *flag_empty[] = {"test", "--quiet=", NULL};
    PD_EXPECT(parse_more(&m, 2, flag) == 2 && m.quiet == 0, "a flag given =1 is refused and not set");
    PD_EXPECT(parse_more(&m, 2, flag_empty) == 2, "a flag given = is refused");
    char *empty_repeat[] = {"test", "--note=", NULL};
    PD_EXPECT(parse_more(&m, 2, empty_repeat) == 2 && m.n_notes == 0, "--note= is a missing value");
    /* "--x=v" does not split an operand or a short option */
    char *operand[] = {"test", "a=b.db", NULL};
    PD_EXPECT(parse_more(&m, 2, operand) == 0 && m.n_files == 1 && !strcmp(m.files[0], "a=b.db"),
              "an operand with '=' stays whole");
}

/* The shared rows: every one in a table, every row a line of the usage with its help, and each parses. */
PD_TEST(cli_args, usage_lists_every_row_of_the_shared_definitions)
{
    const char *substrate = "pa6";
    pd_mesh_level mesh = PD_MESH_STANDARD;
    pd_impact_method method = PD_METHOD_ALE;
    double diameter = 0, density = 0;
    int n_diameter = 0, given = 0;
    pd_nozzle_input in;
    pd_nozzle_input_default(&in);
    const pd_cli_opt opts[] = {
        pd_cli_row_substrate(&substrate),
        pd_cli_row_mesh(&mesh),
        pd_cli_row_method(&method),
        pd_cli_row_diameter_um(&diameter, &n_diameter),
        PD_CLI_PARTICLE_ROWS(&density),
        PD_CLI_PROCESS_ROWS(&in, &given),
        {0},
    };
    char *text = usage_text("usage:\n", opts, NULL, NULL);
    PD_EXPECT(text != NULL, "the usage in memory");
    int rows = 0;
    for (const pd_cli_opt *o = opts; o->name || o->dst; o++, rows++) {
        char head[128], help[128];
        snprintf(head, sizeof head, "\n  %s %s", o->name, o->unit);
        snprintf(help, sizeof help, "%.*s\n", (int)strcspn(o->help, "\n"), o->help);
        const char *at = strstr(text, head);
        PD_EXPECT(at && strstr(at, help) && strchr(at + 1, '\n') == strstr(at, help) + strlen(help) - 1,
                  "the usage has the line '%s ... %s'; got:\n%s", head + 1, help, text);
    }
    PD_EXPECT_INT(rows, 16, "substrate, mesh, method, diameter, 2 particle and 10 process rows");
    char *argv[] = {"test", "--substrate=x.json", "--mesh", "fine", "--method=erosion", "--diameter=12", "--material",
                    "Sn",   "--standoff-mm",      "40",     NULL};
    PD_EXPECT_INT(pd_cli_parse("test", opts, 10, argv), 0, "the shared rows parse");
    PD_EXPECT(!strcmp(substrate, "x.json") && mesh == PD_MESH_FINE && method == PD_METHOD_EROSION && diameter == 12 &&
                  n_diameter == 1 && fabs(in.standoff_m - 0.04) < 1e-12 && given == 1,
              "substrate %s, mesh %d, method %d, diameter %g (%d), standoff %g m, given %d", substrate, mesh, method,
              diameter, n_diameter, in.standoff_m, given);
    PD_EXPECT_NEAR(density, 7.31, 0.05, "--material Sn is tin's density, about 7.3 g/cm3");
    char *bad[] = {"test", "--method", "euler", NULL};
    PD_EXPECT_INT(pd_cli_parse("test", opts, 3, bad), 2, "--method euler is refused");
    free(text);
}
