/* test_cli_args.c — the subcommands' option table (cli/cli_args.h): pd_cli_parse takes each kind of row,
 * refuses an unknown option, a missing value and a value out of range with exit status 2, answers --help
 * with -1, and pd_cli_usage prints the same rows as the usage. */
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
        {.kind = PD_CLI_PARTICLE, .dst = &f->density_g_cm3},
        {.kind = PD_CLI_PROCESS, .dst = &f->in, .count = &f->process_given},
        {0},
    };
    return pd_cli_parse("test", opts, argc, argv);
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
        {.kind = PD_CLI_PARTICLE, .dst = &x},
        {0},
    };
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    PD_EXPECT(out != NULL, "open_memstream");
    pd_cli_usage(out, "usage: polydep test\n", opts, "end\n");
    fclose(out);
    int ok = !strncmp(text, "usage: polydep test\n  --diameter UM[,UM...]       particle diameters in um (30)\n", 78) &&
             strstr(text, pd_cli_particle_usage) && len > 4 && !strcmp(text + len - 4, "end\n");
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
    char *text = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&text, &len);
    PD_EXPECT(out != NULL, "open_memstream");
    pd_cli_usage(out, "", opts, NULL);
    fclose(out);
    const char *want = "  --method ale|erosion        one\n"
                       "                              two\n"
                       "output:\n"
                       "  --quiet                     no progress bar\n";
    PD_EXPECT(!strcmp(text, want), "got:\n%s\nwant:\n%s", text, want);
    free(text);
}
