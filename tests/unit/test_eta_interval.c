/* test_eta_interval.c — the interval around eta from its parts (include/polydep/eta_interval.h): the
 * quadrature sum in closed form, the clip to [0, 1], the verdicts, and the probability width. */
#include <math.h>
#include "harness.h"
#include "polydep/coverage.h"
#include "polydep/eta_interval.h"

PD_TEST(eta_interval, parts_add_in_quadrature)
{
    pd_eta_parts p = {.has_discretisation = 1,
                      .discretisation = 0.03,
                      .has_material = 1,
                      .material_lo = 0.81,
                      .material_hi = 0.89,
                      .has_interpolation = 1,
                      .interpolation = 0.0};
    double lo, hi;
    pd_error e;
    PD_EXPECT(pd_eta_interval(0.85, &p, &lo, &hi, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(lo, 0.85 - 0.05, 1e-12, "below: sqrt(0.03^2 + 0.04^2)");
    PD_EXPECT_NEAR(hi, 0.85 + 0.05, 1e-12, "above: sqrt(0.03^2 + 0.04^2)");
    pd_eta_parts none = {0};
    PD_EXPECT(pd_eta_interval(0.85, &none, &lo, &hi, &e) == PD_OK && lo == 0.85 && hi == 0.85,
              "no parts: a point (%g..%g)", lo, hi);
    pd_eta_parts wide = {.has_interpolation = 1, .interpolation = 0.2};
    PD_EXPECT(pd_eta_interval(0.95, &wide, &lo, &hi, &e) == PD_OK && hi == 1.0 && fabs(lo - 0.75) < 1e-12,
              "clipped at 1: %g..%g", lo, hi);
    pd_eta_parts bad = {.has_material = 1, .material_lo = 0.9, .material_hi = 0.8};
    PD_EXPECT(pd_eta_interval(0.85, &bad, &lo, &hi, &e) == PD_EINVAL, "reversed material range refused");
}

PD_TEST(eta_interval, contains_the_finer_answer)
{
    /* the discretisation part is |eta_finer - eta|: whatever the other parts, the finer eta is inside */
    static const double eta[3] = {0.741, 0.923, 0.987}, finer[3] = {0.739, 0.896, 0.977};
    for (int i = 0; i < 3; i++) {
        pd_eta_parts p = {.has_discretisation = 1,
                          .discretisation = fabs(finer[i] - eta[i]),
                          .has_material = 1,
                          .material_lo = eta[i] - 0.01,
                          .material_hi = eta[i] + 0.005};
        double lo, hi;
        pd_error e;
        PD_EXPECT(pd_eta_interval(eta[i], &p, &lo, &hi, &e) == PD_OK, "%s", e.msg);
        PD_EXPECT(lo <= finer[i] && finer[i] <= hi, "finer %g in %g..%g", finer[i], lo, hi);
    }
}

PD_TEST(eta_interval, verdicts)
{
    PD_EXPECT(pd_eta_verdict_of(0.82, 0.9, 0.8) == PD_VERDICT_DEPOSIT, "all above: deposit");
    PD_EXPECT(pd_eta_verdict_of(0.6, 0.8, 0.8) == PD_VERDICT_REBOUND, "at or below: rebound");
    PD_EXPECT(pd_eta_verdict_of(0.78, 0.83, 0.8) == PD_VERDICT_BORDERLINE, "straddles: borderline");
    PD_EXPECT(pd_eta_verdict_of(0.8, 0.8, 0.8) == PD_VERDICT_REBOUND, "a point at the threshold: as eta > 0.8");
    /* far from the threshold with the widest parts seen (0.05 each): never borderline */
    pd_eta_parts p = {.has_discretisation = 1,
                      .discretisation = 0.05,
                      .has_material = 1,
                      .material_lo = 0.45,
                      .material_hi = 0.55,
                      .has_interpolation = 1,
                      .interpolation = 0.05};
    double lo, hi;
    pd_error e;
    PD_EXPECT(pd_eta_interval(0.5, &p, &lo, &hi, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(pd_eta_verdict_of(lo, hi, 0.8) == PD_VERDICT_REBOUND, "0.5 +- 0.087 is a rebound");
}

PD_TEST(eta_interval, probability_widens_with_the_interval)
{
    pd_coverage_model m;
    pd_coverage_model_default(&m);
    double w = m.eta_width, eta = 0.85;
    PD_EXPECT(pd_eta_interval_sd(eta, eta, eta, 0.8) == 0, "no interval, no extra width");
    double s = pd_eta_interval_sd(eta, eta - 0.1645, eta + 0.02, 0.8);
    PD_EXPECT_NEAR(s, 0.1, 1e-12, "the lower side over 1.645");
    pd_coverage_model wide = m;
    wide.eta_width = sqrt(w * w + s * s);
    double p0 = pd_coverage_probability(&m, eta), p1 = pd_coverage_probability(&wide, eta);
    PD_EXPECT(p1 < p0 && p1 > 0.5, "probability %g below the point one %g, above 0.5", p1, p0);
}
