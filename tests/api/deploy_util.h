/* deploy_util.h — test support for the deployment tests (systemd units, notify, nginx): files of the
 * source tree, shell commands with their output, free loopback ports, sockets with deadlines. */
#ifndef PD_TEST_DEPLOY_UTIL_H
#define PD_TEST_DEPLOY_UTIL_H
#include <stddef.h>

/* Path of a file of the source tree ("deploy/nginx.conf"): relative to the working directory when it is
 * there, else next to the build directory holding run_tests. */
const char *pd_src_path(const char *rel, char *buf, size_t size);
/* Read a whole file into a malloc'd NUL-terminated string; NULL when unreadable. */
char *pd_read_file(const char *path);
/* Write text to path; 0 on success. */
int pd_write_file(const char *path, const char *text);
/* Replace every occurrence of from by to in a malloc'd string (freed); returns the new string or NULL.
 * *count gets the number of replacements. */
char *pd_replace_all(char *s, const char *from, const char *to, int *count);
/* Run `sh -c cmd` with stderr folded into stdout; *out gets the malloc'd output. Returns the exit status,
 * or -1 when the shell could not run. */
int pd_run_capture(const char *cmd, char **out);
/* A loopback TCP port that was free a moment ago, or 0. */
int pd_free_port(void);
/* Wait up to timeout_ms for a datagram on fd; its length, or -1 on timeout. */
long pd_recv_timeout(int fd, char *buf, size_t size, int timeout_ms);
/* Milliseconds on the monotonic clock. */
long long pd_now_ms(void);
void pd_sleep_ms(int ms);

#endif
