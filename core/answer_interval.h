/* answer_interval.h — the eta interval of a prediction answer (include/polydep/eta_interval.h): the parts
 * this answer has computed, the interval, the three-way verdict, and the wider probability it implies.
 *
 * The daemon never solves for an interval. An exact answer (a cached or solved key) gets the parts whose
 * results the cache already holds (pd_answer_parts_lookup): discretisation from the same key one mesh level
 * finer, material from the same key under each ensemble member's material version (the set's version +
 * "+mNN", NN = 01..PD_ETA_ENSEMBLE_MEMBERS, the sets of schema/calibration/ID_ensemble). An interpolated
 * answer gets the interpolation part. What is missing is named in eta_interval_parts.not_computed. */
#ifndef PD_ANSWER_INTERVAL_H
#define PD_ANSWER_INTERVAL_H
#include <cjson/cJSON.h>
#include "cache.h"
#include "polydep/coverage.h"
#include "polydep/status.h"
#include "polydep/eta_interval.h"

/* What the cache holds for the parts of one exact answer. */
typedef struct pd_answer_parts {
    char mesh[16];       /* the answer's mesh level */
    char finer_mesh[16]; /* the next finer level, "" when the answer's is the finest */
    int has_finer;
    double eta_finer;   /* the finer level's cached eta (has_finer) */
    int members_cached; /* ensemble members with a cached result at the key, of PD_ETA_ENSEMBLE_MEMBERS */
    double member_lo, member_hi;
    int unread; /* the cache could not be read: no part, and the answer says so */
} pd_answer_parts;

/* Look up the finer level's and the members' results for key k on c: 1 + PD_ETA_ENSEMBLE_MEMBERS point
 * reads, no solve. */
pd_status pd_answer_parts_lookup(pd_cache *c, const pd_cache_key *k, pd_answer_parts *out, pd_error *err);

/* Add "eta_interval" [lo, hi], "interval_verdict" (deposit, rebound, borderline) and "eta_interval_parts"
 * (each computed part by name, and "not_computed": the parts this answer lacks, and why) to answer.
 * interp_error >= 0 is the interpolation's error estimate (< 0: not interpolated); cached (may be NULL) what
 * pd_answer_parts_lookup found: the discretisation part when the finer level is cached, the material part
 * when every member is. Widens cm->eta_width to sqrt(w^2 + s^2) with s from pd_eta_interval_sd, so the
 * deposition probability follows the interval (unchanged for an answer with no part). PD_OK, or PD_ENOMEM
 * when out of memory. */
pd_status pd_answer_add_interval(cJSON *answer, double eta, double threshold, double interp_error,
                                 const pd_answer_parts *cached, pd_coverage_model *cm);

#endif
