/* answer_interval.c — the eta interval of a prediction answer (answer_interval.h). Today an answer from the
 * daemon has the interpolation part only; the discretisation and material parts come from solves
 * (`polydep eta-interval`) and are named as not computed (docs/critical-velocity.md sec. 4). */
#include <math.h>
#include "answer_interval.h"
#include "jsonutil.h"
#include "polydep/eta_interval.h"

pd_status pd_answer_add_interval(cJSON *answer, double eta, double threshold, double interp_error,
                                 pd_coverage_model *cm)
{
    pd_eta_parts parts = {0};
    if (interp_error >= 0) {
        parts.has_interpolation = 1;
        parts.interpolation = interp_error;
    }
    double lo = eta, hi = eta;
    pd_error err;
    if (pd_eta_interval(eta, &parts, &lo, &hi, &err)) lo = hi = eta;
    double s = pd_eta_interval_sd(eta, lo, hi, threshold);
    cm->eta_width = sqrt(cm->eta_width * cm->eta_width + s * s);
    cJSON *iv = cJSON_CreateArray(), *p = cJSON_CreateObject(), *missing = cJSON_CreateArray();
    int bad = !iv || !p || !missing;
    bad |= pd_json_add(iv, NULL, cJSON_CreateNumber(lo)) | pd_json_add(iv, NULL, cJSON_CreateNumber(hi));
    if (parts.has_interpolation)
        bad |= pd_json_add(p, "interpolation", cJSON_CreateNumber(parts.interpolation));
    else
        bad |= pd_json_add(missing, NULL, cJSON_CreateString("interpolation (not interpolated)"));
    bad |= pd_json_add(missing, NULL, cJSON_CreateString("discretisation (polydep eta-interval)"));
    bad |= pd_json_add(missing, NULL, cJSON_CreateString("material (polydep eta-interval --ensemble)"));
    bad |= pd_json_add(p, "not_computed", missing);
    bad |= pd_json_add(answer, "eta_interval", iv);
    bad |= pd_json_add(answer, "interval_verdict",
                       cJSON_CreateString(pd_eta_verdict_str(pd_eta_verdict_of(lo, hi, threshold))));
    bad |= pd_json_add(answer, "eta_interval_parts", p);
    return bad ? PD_ENOMEM : PD_OK;
}
