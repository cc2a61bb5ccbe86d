/* logfmt.h — text that leaves the process safely: logfmt values for the journal and valid UTF-8 for JSON.
 *
 * A request path, a method or an error message can carry a newline, a quote or bytes that are not UTF-8
 * (GET /nope%0alevel=error writes its own log line if printed raw). Every value a log line or a problem
 * document takes from outside goes through one of these. */
#ifndef PD_LOGFMT_H
#define PD_LOGFMT_H
#include <stddef.h>

/* s as one double-quoted logfmt value in buf (cap bytes, NUL-terminated): '"' and '\' escaped, \n \r \t as
 * such, other control bytes, DEL and every byte >= 0x80 as \xHH; cut with "..." when it does not fit. NULL s
 * gives "-". Returns buf. */
const char *pd_logfmt_quote(char *buf, size_t cap, const char *s);

/* pd_logfmt_quote into a buffer of its own, for use inside one fprintf call (the compound literal lives to
 * the end of the enclosing block). */
#define PD_LOGQ(s) pd_logfmt_quote((char[320]){0}, 320, (s))

/* s with every byte that is not part of a well-formed UTF-8 sequence (RFC 3629: overlong forms, surrogates
 * and code points past U+10FFFF included) replaced by U+FFFD; malloc'd, NULL when out of memory. */
char *pd_utf8_sanitize(const char *s);

/* 1 when the n bytes at s are well-formed UTF-8 (RFC 3629), else 0 with *bad_at the offset of the first
 * byte that is not. */
int pd_utf8_valid(const char *s, size_t n, size_t *bad_at);

#endif
