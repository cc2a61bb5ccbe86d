/* status.h — the one result-code convention of the polydep library.
 *
 * Every operation that can fail returns a pd_status and, where the caller passes one, fills a pd_error
 * with a message a user can act on ("diameter_um must be in 1..200, got 0"). PD_OK is zero so that
 * `if (rc) goto err;` reads naturally. */
#ifndef PD_STATUS_H
#define PD_STATUS_H

typedef enum pd_status {
    PD_OK = 0,
    PD_EINVAL,    /* an argument is out of range or inconsistent */
    PD_ENOMEM,    /* an allocation failed */
    PD_ENUMERIC,  /* a numerical method did not converge or produced a non-finite value */
    PD_EIO,       /* a file could not be read or written */
    PD_ECANCELED, /* the caller asked to stop (progress callback returned non-zero) */
    PD_ENOTFOUND, /* a named thing (material, file, job) does not exist */
    PD_EINTERNAL  /* a broken invariant: a bug in polydep */
} pd_status;

#define PD_ERROR_MSG_MAX 256

typedef struct pd_error {
    char msg[PD_ERROR_MSG_MAX];
} pd_error;

/* Format a message into err (if err is non-NULL) and return rc, so `return pd_fail(err, PD_EINVAL, ...)`. */
pd_status pd_fail(pd_error *err, pd_status rc, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* A short constant name for a status ("invalid argument"). */
const char *pd_status_str(pd_status rc);

#endif
