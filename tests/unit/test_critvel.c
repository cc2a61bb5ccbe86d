/* test_critvel.c — the lowest-crossing search (include/polydep/critvel.h) against closed-form responses
 * (an eta-like 1 - (v0/v)^2, a step, a response with two crossings, a line), its outcomes and errors,
 * the lowest-pressure inverse of the nozzle model against the forward model, and a powder's mass-fraction
 * velocities (pd_critvel_powder) against the log-normal closed form. */
#include <math.h>
#include <string.h>
#include "harness.h"
#include "polydep/critvel.h"

/* eta of a particle that keeps the kinetic energy of v0 whatever its speed: 1 - (v0/v)^2 */
static pd_status eta_like(void *ctx, double v, double *y, pd_error *err)
{
    (void)err;
    double v0 = *(const double *)ctx;
    *y = 1.0 - (v0 / v) * (v0 / v);
    return PD_OK;
}

static pd_status step_at(void *ctx, double v, double *y, pd_error *err)
{
    (void)err;
    *y = v < *(const double *)ctx ? 0.70 : 0.85; /* like element deletion's jump */
    return PD_OK;
}

/* crosses 0.8 upward at 200, falls below at 400, up again at 600 */
static pd_status two_crossings(void *ctx, double v, double *y, pd_error *err)
{
    (void)ctx;
    (void)err;
    *y = 0.8 + 0.1 * sin(M_PI * (v - 200.0) / 200.0);
    return PD_OK;
}

static pd_status linear(void *ctx, double v, double *y, pd_error *err)
{
    (void)ctx;
    (void)err;
    *y = (v - 100.0) / 250.0;
    return PD_OK;
}

static pd_status failing(void *ctx, double v, double *y, pd_error *err)
{
    (void)ctx;
    *y = 0;
    return v > 250 ? pd_fail(err, PD_ENUMERIC, "solver diverged at %g m/s", v) : (*y = 0.1, PD_OK);
}

static const pd_critvel_options opt50 = {.x_lo = 100, .x_hi = 1000, .step = 50, .tol = 0.5};

PD_TEST(critvel, smooth_root_matches_closed_form)
{
    double v0 = 120.0, want = v0 / sqrt(0.2); /* 1 - (v0/v)^2 = 0.8 */
    pd_critvel_result r;
    pd_error e;
    PD_EXPECT(pd_critvel_find(eta_like, &v0, 0.8, &opt50, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_FOUND, "outcome %d", (int)r.outcome);
    PD_EXPECT_NEAR(r.x_crit, want, 0.5, "critical velocity of 1-(v0/v)^2 = 0.8");
    PD_EXPECT(r.bracket_lo <= want && want <= r.bracket_hi && r.bracket_hi - r.bracket_lo <= 0.5,
              "bracket %g..%g holds %g and is <= 0.5 wide", r.bracket_lo, r.bracket_hi, want);
    PD_EXPECT(r.y_lo < 0.8 && r.y_hi >= 0.8, "bracket values %g, %g straddle 0.8", r.y_lo, r.y_hi);
    PD_EXPECT(r.sample_lo == 250 && r.sample_hi == 300, "sampling bracket %g..%g", r.sample_lo, r.sample_hi);
    /* 5 samples (100..300) and a few Brent steps; never a sample above the first crossing */
    PD_EXPECT(r.n_evals <= 14, "%d evaluations", r.n_evals);
    for (int i = 0; i < r.n_evals; i++)
        PD_EXPECT(r.x[i] <= 300, "evaluated %g above the sampling bracket", r.x[i]);
}

PD_TEST(critvel, step_is_bracketed_to_tolerance)
{
    double at = 251.5;
    pd_critvel_result r;
    pd_error e;
    PD_EXPECT(pd_critvel_find(step_at, &at, 0.8, &opt50, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_FOUND, "outcome %d", (int)r.outcome);
    PD_EXPECT(r.bracket_lo < at && at <= r.bracket_hi, "bracket %g..%g holds the step at %g", r.bracket_lo,
              r.bracket_hi, at);
    PD_EXPECT(r.bracket_hi - r.bracket_lo <= 0.5, "bracket width %g", r.bracket_hi - r.bracket_lo);
    PD_EXPECT_NEAR(r.x_crit, at, 0.5, "estimate at the step");
}

PD_TEST(critvel, lowest_of_several_crossings)
{
    pd_critvel_options o = {.x_lo = 100, .x_hi = 800, .step = 30, .tol = 0.1};
    pd_critvel_result r;
    pd_error e;
    PD_EXPECT(pd_critvel_find(two_crossings, NULL, 0.85, &o, &r, &e) == PD_OK, "%s", e.msg);
    /* 0.8 + 0.1 sin(pi (v-200)/200) = 0.85 first at v = 200 + 200/6 */
    PD_EXPECT_NEAR(r.x_crit, 200.0 + 200.0 / 6.0, 0.1, "the lowest crossing");
}

PD_TEST(critvel, outcomes_outside_the_range)
{
    double v0 = 120.0;
    pd_critvel_result r;
    pd_error e;
    pd_critvel_options high = {.x_lo = 400, .x_hi = 1000, .step = 50, .tol = 1};
    PD_EXPECT(pd_critvel_find(eta_like, &v0, 0.8, &high, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_BELOW_RANGE && r.n_evals == 1 && isnan(r.x_crit),
              "already above at the range's start: outcome %d, %d evaluations", (int)r.outcome, r.n_evals);
    pd_critvel_options low = {.x_lo = 100, .x_hi = 240, .step = 50, .tol = 1};
    PD_EXPECT(pd_critvel_find(eta_like, &v0, 0.8, &low, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_ABOVE_RANGE && r.x[r.n_evals - 1] == 240,
              "never reached: outcome %d, last sample at the range end %g", (int)r.outcome, r.x[r.n_evals - 1]);
}

PD_TEST(critvel, errors_are_returned)
{
    pd_critvel_result r;
    pd_error e;
    PD_EXPECT(pd_critvel_find(failing, NULL, 0.8, &opt50, &r, &e) == PD_ENUMERIC && strstr(e.msg, "300 m/s"),
              "the callback's failure and message come back: %s", e.msg);
    pd_critvel_options bad = {.x_lo = 500, .x_hi = 100, .step = 50, .tol = 1};
    PD_EXPECT(pd_critvel_find(linear, NULL, 0.8, &bad, &r, &e) == PD_EINVAL, "reversed range refused");
    pd_critvel_options many = {.x_lo = 0, .x_hi = 1000, .step = 1, .tol = 1};
    PD_EXPECT(pd_critvel_find(linear, NULL, 0.8, &many, &r, &e) == PD_EINVAL, "1001 samples refused: %s", e.msg);
}

PD_TEST(critvel, interval_by_slope)
{
    pd_critvel_result r;
    pd_error e;
    /* the secant lands exactly on 0.8 at 300: the bracket is still narrowed to tol */
    PD_EXPECT(pd_critvel_find(linear, NULL, 0.8, &opt50, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.bracket_hi - r.bracket_lo <= 0.5 && r.bracket_lo < 300 && r.bracket_hi >= 300,
              "bracket %g..%g around an exact hit", r.bracket_lo, r.bracket_hi);
    PD_EXPECT(pd_critvel_find(linear, NULL, 0.81, &opt50, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(r.x_crit, 302.5, 0.5, "(v - 100)/250 = 0.81");
    double lo, hi;
    /* slope 1/250: eta +- 0.02 moves the crossing by -+ 5 m/s */
    PD_EXPECT(pd_critvel_interval(&r, 0.02, 0.02, &lo, &hi, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(lo, r.x_crit - 5.0, 1e-9, "lower end");
    PD_EXPECT_NEAR(hi, r.x_crit + 5.0, 1e-9, "upper end");
    /* only an upward uncertainty of the response: only the lower end moves (down) */
    PD_EXPECT(pd_critvel_interval(&r, 0.0, 0.04, &lo, &hi, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT_NEAR(lo, r.x_crit - 10.0, 1e-9, "lower end");
    PD_EXPECT(hi == r.bracket_hi, "upper end is the bracket's: %g vs %g", hi, r.bracket_hi);
}

PD_TEST(critvel, lowest_pressure_inverts_the_nozzle)
{
    pd_nozzle_input in;
    pd_nozzle_input_default(&in); /* air, 25 C, generic-low-pressure, 30 mm, Cu 30 um */
    pd_nozzle_result fwd;
    pd_error e;
    in.p0_pa = 0.7e6;
    PD_EXPECT(pd_nozzle_solve(&in, &fwd, &e) == PD_OK, "%s", e.msg);
    pd_critvel_result r;
    PD_EXPECT(pd_critvel_pressure(&in, fwd.impact_velocity_m_s, 0.4e6, 1.0e6, 0.1e6, 100.0, &r, &e) == PD_OK, "%s",
              e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_FOUND, "outcome %d", (int)r.outcome);
    PD_EXPECT_NEAR(r.x_crit, 0.7e6, 100.0, "the pressure that gave this impact velocity");
    PD_EXPECT(r.y_lo < fwd.impact_velocity_m_s && r.y_hi >= fwd.impact_velocity_m_s, "velocities %g, %g around %g",
              r.y_lo, r.y_hi, fwd.impact_velocity_m_s);
    /* 2000 m/s is out of reach for air at up to 1 MPa */
    PD_EXPECT(pd_critvel_pressure(&in, 2000, 0.4e6, 1.0e6, 0.1e6, 100.0, &r, &e) == PD_OK, "%s", e.msg);
    PD_EXPECT(r.outcome == PD_CRITVEL_ABOVE_RANGE, "outcome %d", (int)r.outcome);
}

/* eta(v, d) = 0.6 + 0.0015 (v - 200) + 0.002 (d_um - 30): the critical velocity falls with size, v_cr(d) =
 * 200 + (0.2 - 0.002 (d - 30)) / 0.0015 m/s, so the sizes that deposit at v are those above d*(v), and for a
 * log-normal by mass (D50 30 um, sigma_g 1.08) v_q = v_cr(30 * 1.08^z) with z the standard-normal quantile of
 * 1 - q (z(0.1) = -1.2815516, z(0.5) = 0, z(0.75) = 0.6744898). ctx counts the calls. */
static pd_status eta_of_size(void *ctx, double diameter_m, double v, double *y, pd_error *err)
{
    (void)err;
    (*(int *)ctx)++;
    *y = 0.6 + 0.0015 * (v - 200) + 0.002 * (1e6 * diameter_m - 30);
    return PD_OK;
}

static double vcr_of_um(double d_um)
{
    return 200 + (0.2 - 0.002 * (d_um - 30)) / 0.0015;
}

PD_TEST(critvel, powder_fractions_against_the_lognormal_closed_form)
{
    pd_psd psd;
    pd_psd_node nodes[PD_CRITVEL_POWDER_NODES];
    pd_error err;
    PD_EXPECT(pd_psd_from_median_gsd(30e-6, 1.08, &psd, &err) == PD_OK, "psd: %s", err.msg);
    PD_EXPECT(pd_psd_nodes(&psd, PD_CRITVEL_POWDER_NODES, nodes, &err) == PD_OK, "nodes: %s", err.msg);
    const pd_critvel_options o = {.x_lo = 200, .x_hi = 400, .step = 50, .tol = 1};
    static const double q[3] = {0.5, 0.9, 0.25}, z[3] = {0, -1.2815516, 0.6744898};
    pd_critvel_powder_result r;
    int calls = 0;
    PD_EXPECT(pd_critvel_powder(eta_of_size, &calls, 0.8, &o, nodes, PD_CRITVEL_POWDER_NODES, q, 3, &r, &err) == PD_OK,
              "search: %s", err.msg);
    PD_EXPECT(r.n_nodes == PD_CRITVEL_POWDER_NODES && r.n_fractions == 3, "counts %zu, %zu", r.n_nodes, r.n_fractions);
    int evals = 0;
    for (size_t i = 0; i < r.n_nodes; i++) {
        PD_EXPECT(r.node_outcome[i] == PD_CRITVEL_FOUND, "node %zu found", i);
        PD_EXPECT(fabs(r.node_x_crit[i] - vcr_of_um(1e6 * nodes[i].diameter_m)) <= 1.0, "v_cr of node %zu: %g", i,
                  r.node_x_crit[i]);
        evals += r.node_evals[i];
    }
    PD_EXPECT_INT(evals, calls, "every evaluation is counted at its node");
    for (int i = 0; i < 3; i++) {
        PD_EXPECT(r.fraction[i] == q[i] && r.fraction_outcome[i] == PD_CRITVEL_FOUND, "fraction %g found", q[i]);
        /* F linear between the nine slices' velocities: 0.2 m/s at 90 %; and the search's 1 m/s tolerance */
        double want = vcr_of_um(30 * pow(1.08, z[i]));
        PD_EXPECT(fabs(r.fraction_x[i] - want) <= 1.5, "v at %g of the mass: %g, closed form %g", q[i], r.fraction_x[i],
                  want);
    }
    PD_EXPECT(r.fraction_x[0] == r.node_x_crit[PD_CRITVEL_POWDER_NODES / 2],
              "an odd node count: v_50 is the middle (D50) node's critical velocity");

    /* a range that the large sizes cross below and the small ones above: the fractions say which */
    const pd_critvel_options narrow = {.x_lo = 330, .x_hi = 336, .step = 2, .tol = 1};
    static const double q2[2] = {0.1, 0.95};
    PD_EXPECT(pd_critvel_powder(eta_of_size, &calls, 0.8, &narrow, nodes, PD_CRITVEL_POWDER_NODES, q2, 2, &r, &err) ==
                  PD_OK,
              "narrow: %s", err.msg);
    PD_EXPECT(r.fraction_outcome[0] == PD_CRITVEL_BELOW_RANGE && isnan(r.fraction_x[0]),
              "10 %% deposits below 330 m/s (the largest sizes): %s", pd_critvel_outcome_str(r.fraction_outcome[0]));
    PD_EXPECT(r.fraction_outcome[1] == PD_CRITVEL_ABOVE_RANGE && isnan(r.fraction_x[1]),
              "95 %% needs more than 336 m/s (the smallest sizes): %s", pd_critvel_outcome_str(r.fraction_outcome[1]));

    /* refusals */
    static const double one[1] = {1.0};
    PD_EXPECT(pd_critvel_powder(eta_of_size, &calls, 0.8, &o, nodes, 3, one, 1, &r, &err) == PD_EINVAL,
              "a mass fraction of 1 is refused");
    PD_EXPECT(pd_critvel_powder(eta_of_size, &calls, 0.8, &o, nodes, 0, q, 1, &r, &err) == PD_EINVAL,
              "no nodes is refused");
}
