/* auth.h — bearer-token access for endpoints that cost compute at scale or change data (issue 8).
 * The token comes from --token-file or the POLYDEP_TOKEN environment variable; with none configured
 * those endpoints refuse (403), they are never open. The comparison takes the same time wherever the
 * first differing byte is. */
#ifndef PD_AUTH_H
#define PD_AUTH_H
#include <stddef.h>
#include "http.h"
#include "polydep/status.h"

/* Read the token from path (first line, surrounding whitespace trimmed) into buf. */
pd_status pd_auth_token_load(const char *path, char *buf, size_t n, pd_error *err);

/* 1 when a and b are equal, in time independent of where they differ (depends only on len_b). */
int pd_auth_equal(const char *a, size_t len_a, const char *b, size_t len_b);

/* 1 when req carries "Authorization: Bearer <token>" matching the configured token. Otherwise 0 and a
 * 401 (missing or wrong token) or 403 (no token configured) problem has been queued in *answer. */
int pd_auth_require(pd_request *req, enum MHD_Result *answer);

#endif
