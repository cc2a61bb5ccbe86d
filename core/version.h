/* version.h (server) — build identity: name, release, git revision, solver model version. */
#ifndef PD_SERVER_VERSION_H
#define PD_SERVER_VERSION_H

/* The git revision the binary was built from ("unknown" outside a checkout). */
const char *pd_git_revision(void);

#endif
