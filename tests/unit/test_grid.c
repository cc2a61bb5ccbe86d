/* test_grid.c — map grids and shards: the SPEC forms, SI conversion, numbering, and that the shards of
 * any N partition the grid exactly. */
#include <stdlib.h>
#include <string.h>
#include "grid.h"
#include "harness.h"

static double density_of(const char *id)
{
    return strcmp(id, "Cu") == 0 ? 8960.0 : strcmp(id, "Sn") == 0 ? 7310.0 : -1.0;
}

PD_TEST(grid, grid_parse_ranges_lists_and_units)
{
    pd_grid g;
    pd_error err = {{0}};
    PD_EXPECT(pd_grid_parse("v=200:1000:25;d=10,20.5;p=Cu,Sn", &g, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_INT(g.n_velocity, 33, "200..1000 step 25 inclusive");
    PD_EXPECT_NEAR(g.velocity_m_s[32], 1000.0, 1e-9, "last velocity");
    PD_EXPECT_NEAR(g.velocity_m_s[7], 375.0, 1e-12, "velocity 7 (computed, not accumulated)");
    PD_EXPECT_INT(g.n_diameter, 2, "diameters");
    PD_EXPECT_NEAR(g.diameter_m[1], 20.5e-6, 1e-18, "20.5 um in m");
    PD_EXPECT(pd_grid_resolve(&g, density_of, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_NEAR(g.density_kg_m3[1], 7310.0, 0, "Sn density");
    PD_EXPECT_INT(pd_grid_count(&g), 33 * 2 * 2, "points");
    pd_grid_point pt;
    pd_grid_point_at(&g, 33 * 2 + 33 + 4, &pt); /* ip 1, id 1, iv 4 */
    PD_EXPECT(strcmp(pt.particle_id, "Sn") == 0, "particle of point 103: %s", pt.particle_id);
    PD_EXPECT_NEAR(pt.diameter_m, 20.5e-6, 1e-18, "diameter of point 103");
    PD_EXPECT_NEAR(pt.velocity_m_s, 300.0, 1e-12, "velocity of point 103");
    pd_grid_free(&g);

    PD_EXPECT(pd_grid_parse("rho=8.96;v=300;d=0.5:1.0:0.1", &g, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT_INT(g.n_diameter, 6, "0.5..1.0 step 0.1 keeps the stop despite rounding");
    PD_EXPECT_NEAR(g.density_kg_m3[0], 8960.0, 1e-9, "8.96 g/cm3 in kg/m3");
    PD_EXPECT(g.particle_id[0][0] == '\0', "rho= axis has no ids");
    pd_grid_free(&g);

    static const char *const bad[] = {
        "v=300;d=10",   "v=300;d=10;p=Cu;rho=8", "v=-1;d=10;p=Cu",   "v=1:0:1;d=1;p=Cu", "v=1:2:0;d=1;p=Cu",
        "v=x;d=1;p=Cu", "v=1;v=2;d=1;p=Cu",      "q=1;v=1;d=1;p=Cu", "v=1;d=1;p=Cu,",    "v=1:1e9:1;d=1;p=Cu"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        PD_EXPECT(pd_grid_parse(bad[i], &g, &err) == PD_EINVAL, "'%s' was accepted", bad[i]);
    PD_EXPECT(pd_grid_parse("v=1;d=1;p=Xx", &g, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(pd_grid_resolve(&g, density_of, &err) == PD_ENOTFOUND, "unknown particle resolved");
    pd_grid_free(&g);
}

PD_TEST(grid, grid_shards_partition_the_grid)
{
    pd_grid g;
    pd_error err = {{0}};
    PD_EXPECT(pd_grid_parse("v=100:1000:10;d=5:50:5;rho=1,2,3", &g, &err) == PD_OK, "%s", err.msg);
    long total = pd_grid_count(&g);
    PD_EXPECT_INT(total, 91 * 10 * 3, "points");
    static const long ns[] = {1, 2, 7, 8, 64, 2730, 5000};
    for (size_t j = 0; j < sizeof ns / sizeof ns[0]; j++) {
        long n = ns[j], sum = 0, lo = total, hi = 0;
        for (long i = 0; i < n; i++) {
            long s = pd_grid_shard_size(&g, i, n);
            sum += s;
            lo = s < lo ? s : lo;
            hi = s > hi ? s : hi;
        }
        PD_EXPECT_INT(sum, total, "shard sizes add up to the grid");
        PD_EXPECT(hi - lo <= 1, "N=%ld: shards differ by more than one point (%ld..%ld)", n, lo, hi);
    }
    long i, n;
    PD_EXPECT(pd_grid_shard_parse("3/8", &i, &n, &err) == PD_OK && i == 3 && n == 8, "3/8: %s", err.msg);
    static const char *const bad[] = {"8/8", "-1/8", "1/0", "1", "1/", "/8", "a/8", "1/8x"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++)
        PD_EXPECT(pd_grid_shard_parse(bad[k], &i, &n, &err) == PD_EINVAL, "shard '%s' accepted", bad[k]);
    pd_grid_free(&g);
}
