/* status.c — result codes and error messages (include/polydep/status.h). */
#include <stdarg.h>
#include <stdio.h>
#include "polydep/status.h"

pd_status pd_fail(pd_error *err, pd_status rc, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return rc;
}

const char *pd_status_str(pd_status rc)
{
    switch (rc) {
    case PD_OK:
        return "ok";
    case PD_EINVAL:
        return "invalid argument";
    case PD_ENOMEM:
        return "out of memory";
    case PD_ENUMERIC:
        return "numerical failure";
    case PD_EIO:
        return "i/o error";
    case PD_ECANCELED:
        return "canceled";
    case PD_ENOTFOUND:
        return "not found";
    case PD_EINTERNAL:
        return "internal error";
    }
    return "unknown status";
}
