/* notify.h — systemd's readiness and watchdog protocol (sd_notify(3)) without libsystemd.
 *
 * Under `Type=notify` systemd passes NOTIFY_SOCKET, the address of an AF_UNIX datagram socket (a path, or
 * "@name" for the abstract namespace); the daemon sends "READY=1" once it serves, "WATCHDOG=1" at least
 * every WATCHDOG_USEC microseconds when `WatchdogSec=` is set, and "STOPPING=1" when it begins to stop
 * (sd_notify(3), systemd.service(5)). Outside systemd NOTIFY_SOCKET is unset and every call is a no-op.
 *
 * The watchdog is a thread that pings only after the daemon's own HTTP side answered GET /healthz over
 * loopback, so a wedged thread pool stops the pings and systemd restarts the service. */
#ifndef PD_NOTIFY_H
#define PD_NOTIFY_H
#include "polydep/status.h"

/* Send one state string ("READY=1", "STOPPING=1", ...) to the socket named by NOTIFY_SOCKET.
 * PD_OK without sending when NOTIFY_SOCKET is unset or empty. */
pd_status pd_notify(const char *state, pd_error *err);

/* The same to an explicit address (a path, or "@name" for the abstract namespace). */
pd_status pd_notify_to(const char *socket_addr, const char *state, pd_error *err);

/* One loopback health probe: connect to addr:port (0.0.0.0 probes 127.0.0.1), send GET /healthz and
 * read the status line within timeout_ms. PD_OK on "HTTP/1.x 200", PD_EIO otherwise. */
pd_status pd_watchdog_probe(const char *addr, int port, int timeout_ms, pd_error *err);

typedef struct pd_watchdog pd_watchdog;

/* Start the pinger: every interval_us / 2 it probes addr:port and, when the probe passes, sends
 * "WATCHDOG=1" to socket_addr. */
pd_status pd_watchdog_start(const char *socket_addr, long long interval_us, const char *addr, int port,
                            pd_watchdog **out, pd_error *err);

/* Start the pinger from the environment systemd sets (NOTIFY_SOCKET, WATCHDOG_USEC, WATCHDOG_PID).
 * *out is NULL, with PD_OK, when no watchdog was asked for this process. */
pd_status pd_watchdog_start_from_env(const char *addr, int port, pd_watchdog **out, pd_error *err);

/* Number of pings sent so far (for tests and logs). */
long pd_watchdog_pings(const pd_watchdog *wd);

/* Stop and join the thread, free wd. NULL is allowed. */
void pd_watchdog_stop(pd_watchdog *wd);

#endif
