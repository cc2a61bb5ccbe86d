/* answer_interval.h — the eta interval of a prediction answer (include/polydep/eta_interval.h): the parts
 * this answer has computed, the interval, the three-way verdict, and the wider probability it implies. */
#ifndef PD_ANSWER_INTERVAL_H
#define PD_ANSWER_INTERVAL_H
#include <cjson/cJSON.h>
#include "polydep/coverage.h"
#include "polydep/status.h"

/* Add "eta_interval" [lo, hi], "interval_verdict" (deposit, rebound, borderline) and "eta_interval_parts"
 * (each computed part by name, and "not_computed": the parts this answer lacks) to answer. interp_error >= 0
 * is the interpolation's error estimate (< 0: not interpolated). Widens cm->eta_width to sqrt(w^2 + s^2) with
 * s from pd_eta_interval_sd, so the deposition probability follows the interval (unchanged for an answer
 * with no part). PD_OK, or PD_ENOMEM when out of memory. */
pd_status pd_answer_add_interval(cJSON *answer, double eta, double threshold, double interp_error,
                                 pd_coverage_model *cm);

#endif
