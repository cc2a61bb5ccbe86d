/* version.c — the git revision, injected by the Makefile (-DPD_GIT_REV). */
#include "version.h"

#ifndef PD_GIT_REV
#define PD_GIT_REV "unknown"
#endif

const char *pd_git_revision(void)
{
    return PD_GIT_REV;
}
