/* auth.c — bearer tokens (auth.h). */
#include <ctype.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include "auth.h"
#include "server.h"

pd_status pd_auth_token_load(const char *path, char *buf, size_t n, pd_error *err)
{
    FILE *f = fopen(path, "r");
    if (!f) return pd_fail(err, PD_EIO, "cannot read the token file %s", path);
    char line[1024];
    if (!fgets(line, sizeof line, f)) line[0] = '\0';
    fclose(f);
    char *s = line, *e;
    while (*s && isspace((unsigned char)*s))
        s++;
    e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    if (strlen(s) < 16) return pd_fail(err, PD_EINVAL, "the token in %s is shorter than 16 characters", path);
    if (strlen(s) >= n) return pd_fail(err, PD_EINVAL, "the token in %s is longer than %zu characters", path, n - 1);
    memcpy(buf, s, strlen(s) + 1);
    return PD_OK;
}

int pd_auth_equal(const char *a, size_t len_a, const char *b, size_t len_b)
{
    unsigned char diff = len_a != len_b;
    for (size_t i = 0; i < len_b; i++)
        diff |= (unsigned char)((i < len_a ? a[i] : 0) ^ b[i]);
    return diff == 0;
}

int pd_auth_require(pd_request *req, enum MHD_Result *answer)
{
    const char *token = req->srv->cfg.token;
    if (!token[0]) {
        *answer = pd_http_problem(req, 403, NULL, "Authorization",
                                  "this endpoint needs a bearer token and none is configured on the server "
                                  "(start polydepd with --token-file or POLYDEP_TOKEN)");
        return 0;
    }
    const char *h = MHD_lookup_connection_value(req->conn, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
    if (h && strncasecmp(h, "Bearer ", 7) == 0) {
        const char *given = h + 7;
        while (*given == ' ')
            given++;
        if (pd_auth_equal(given, strlen(given), token, strlen(token))) return 1;
    }
    req->www_authenticate = 1;
    *answer = pd_http_problem(req, 401, NULL, "Authorization",
                              h ? "the bearer token is not valid" : "send Authorization: Bearer <token>");
    return 0;
}
