/* harness.h — the test harness: each test a named C function, registered where it is defined.
 *
 *   PD_TEST(tnm, small_strain_moduli) {
 *       double g = ...;
 *       PD_EXPECT_NEAR(g, 1.5e6, 1e-3 * 1.5e6, "initial shear modulus");
 *   }
 *
 * run_tests [FILTER...] runs every test whose "suite.name" starts with one of the filters (all when none),
 * prints one line per test and ends with "N passed, N failed"; the exit status is non-zero on any failure.
 * A failed expectation prints file:line, what was expected and what came, and ends that test.
 * Set PD_VERIFY=1 to also run the heavy tests registered with PD_VERIFY_TEST (make verify). */
#ifndef PD_HARNESS_H
#define PD_HARNESS_H
#include <math.h>

typedef struct pd_test_ctx pd_test_ctx;
typedef void (*pd_test_fn)(pd_test_ctx *t);

void pd_test_register(const char *suite, const char *name, pd_test_fn fn, int heavy);
void pd_test_fail(pd_test_ctx *t, const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
int pd_test_failed(const pd_test_ctx *t);
/* Print a note under the test's line (measured figures for reports). */
void pd_test_note(pd_test_ctx *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Path of a built binary ("polydepd"), next to run_tests. */
const char *pd_test_bin(const char *name, char *buf, unsigned long size);

#define PD_TEST_DEFINE_(suite, name, heavy)                                                                            \
    static void pd_t_##suite##_##name(pd_test_ctx *t);                                                                 \
    __attribute__((constructor)) static void pd_reg_##suite##_##name(void)                                             \
    {                                                                                                                  \
        pd_test_register(#suite, #name, pd_t_##suite##_##name, heavy);                                                 \
    }                                                                                                                  \
    static void pd_t_##suite##_##name(pd_test_ctx *t)

#define PD_TEST(suite, name) PD_TEST_DEFINE_(suite, name, 0)
#define PD_VERIFY_TEST(suite, name) PD_TEST_DEFINE_(suite, name, 1)

#define PD_EXPECT(cond, ...)                                                                                           \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            pd_test_fail(t, __FILE__, __LINE__, __VA_ARGS__);                                                          \
            return;                                                                                                    \
        }                                                                                                              \
    } while (0)

/* |got - want| <= tol, with both numbers in the message. */
#define PD_EXPECT_NEAR(got, want, tol, what)                                                                           \
    do {                                                                                                               \
        double pd_g_ = (got), pd_w_ = (want), pd_tol_ = (tol);                                                         \
        if (!(fabs(pd_g_ - pd_w_) <= pd_tol_)) {                                                                       \
            pd_test_fail(t, __FILE__, __LINE__, "%s: expected %.9g +- %.3g, got %.9g", what, pd_w_, pd_tol_, pd_g_);   \
            return;                                                                                                    \
        }                                                                                                              \
    } while (0)

/* Relative: |got - want| <= rel * |want|. */
#define PD_EXPECT_REL(got, want, rel, what) PD_EXPECT_NEAR(got, want, fabs((double)(want)) * (rel), what)

#define PD_EXPECT_INT(got, want, what)                                                                                 \
    do {                                                                                                               \
        long pd_g_ = (long)(got), pd_w_ = (long)(want);                                                                \
        if (pd_g_ != pd_w_) {                                                                                          \
            pd_test_fail(t, __FILE__, __LINE__, "%s: expected %ld, got %ld", what, pd_w_, pd_g_);                      \
            return;                                                                                                    \
        }                                                                                                              \
    } while (0)

#endif
