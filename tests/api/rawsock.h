/* rawsock.h — test support: raw TCP to the daemon, for what libcurl will not send (bad framing, slow or
 * half-sent requests) and for reading exactly what came back before the close. */
#ifndef PD_TEST_RAWSOCK_H
#define PD_TEST_RAWSOCK_H
#include <stddef.h>

double raw_now_s(void);
/* A TCP connection from src (an address in 127/8) to 127.0.0.1:port; -1 on failure. */
int raw_connect_from(const char *src, int port);
/* Send all n bytes (no SIGPIPE); 0, or -1 when the peer closed or reset. */
int raw_send_all(int fd, const char *p, size_t n);
/* Read until the peer closes or timeout_s passes; keeps the first cap-1 bytes in buf (NUL-terminated).
 * Returns 1 if the peer closed (EOF or reset), 0 on timeout. */
int raw_read_to_close(int fd, double timeout_s, char *buf, size_t cap);
/* Connect, send the n bytes of req, read to the close (at most timeout_s). The status of the first response
 * (-1 if none), *closed 1 when the peer closed within timeout_s, *secs the time taken (either may be NULL). */
int raw_exchange(int port, const char *req, size_t n, double timeout_s, char *buf, size_t cap, int *closed,
                 double *secs);

#endif
