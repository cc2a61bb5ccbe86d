/* test_solve.c — the model versions that key the cache (core/solve.h): each method and ALE with damage is a
 * version of its own that reads back as the same model, and a version of another build is refused. */
#include <string.h>
#include "harness.h"
#include "polydep/version.h"
#include "solve.h"

PD_TEST(solve, each_model_has_its_own_version_and_reads_back)
{
    pd_error err = {{0}};
    pd_impact_method m = PD_METHOD_EROSION;
    const char *ale = pd_solve_model_version(PD_METHOD_ALE), *ero = pd_solve_model_version(PD_METHOD_EROSION);
    PD_EXPECT(!strcmp(ale, PD_SOLVER_MODEL_VERSION) && strcmp(ale, ero) != 0, "ale %s, erosion %s", ale, ero);
    PD_EXPECT(pd_solve_version_method(ale, &m, &err) == PD_OK && m == PD_METHOD_ALE, "ale reads back");
    PD_EXPECT(pd_solve_version_method(ero, &m, &err) == PD_OK && m == PD_METHOD_EROSION, "erosion reads back");
    PD_EXPECT(pd_solve_version_damage_strain(ale) == 0 && pd_solve_version_damage_strain(ero) == 0,
              "no damage in the plain versions");
    PD_EXPECT_INT(pd_solve_version_method("pd-impact-0.1", &m, &err), PD_ENOTFOUND, "another build's version");

    pd_cache_key k;
    PD_EXPECT(pd_cache_key_make("pa6", "1", ale, "coarse", 8960, 30e-6, 300, &k, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(pd_solve_key_set_damage(&k, 1.404, &err) == PD_OK, "%s", err.msg);
    PD_EXPECT(!strcmp(k.solver_version, PD_SOLVER_MODEL_BASE "-ale-damage1.40"), "damage version %s (to 0.01)",
              k.solver_version);
    m = PD_METHOD_EROSION;
    PD_EXPECT(pd_solve_version_method(k.solver_version, &m, &err) == PD_OK && m == PD_METHOD_ALE,
              "ALE with damage is ALE");
    PD_EXPECT_NEAR(pd_solve_version_damage_strain(k.solver_version), 1.40, 1e-12, "damage strain read back");
    PD_EXPECT_INT(pd_solve_key_set_damage(&k, 0.001, &err), PD_EINVAL, "a strain that rounds to 0");
    PD_EXPECT_INT(pd_solve_key_set_damage(&k, 150, &err), PD_EINVAL, "a strain above the solver's 100");
    PD_EXPECT(pd_solve_version_damage_strain(PD_SOLVER_MODEL_BASE "-ale-damage1.4x") == 0, "a malformed strain");
}
