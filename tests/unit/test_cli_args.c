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
    int n_sizes;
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
        {.kind = PD_CLI_PROCESS, .dst = &f->in},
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
