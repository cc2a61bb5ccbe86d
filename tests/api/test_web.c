/* test_web.c — polydepd serves the web page compiled into it: /, /app.js and /style.css with their
 * content types and exactly the bytes of server/web/, nothing else under those names, no external
 * resources named by the page. (The page's behaviour is tested in headless Chromium: tests/browser/.) */
#include <string.h>
#include "daemon.h"
#include "embedded.h"
#include "harness.h"

PD_TEST(api_web, web_page_is_served_from_the_binary)
{
    static const struct {
        const char *url, *file, *type;
    } want[] = {
        {"/", "server/web/index.html", "text/html"},
        {"/index.html", "server/web/index.html", "text/html"},
        {"/app.js", "server/web/app.js", "text/javascript"},
        {"/style.css", "server/web/style.css", "text/css"},
    };
    pd_test_daemon d;
    pd_http_reply r;
    PD_EXPECT(pd_daemon_start(&d, 0, NULL) == 0, "polydepd did not start (log in /tmp/pd-test-*)");
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        const pd_embedded_file *f = pd_embedded_find(want[i].file);
        PD_EXPECT(f != NULL, "%s is not embedded", want[i].file);
        if (!f) continue;
        PD_EXPECT(pd_http(&d, "GET", want[i].url, NULL, 0, NULL, &r) == 0, "GET %s: no response", want[i].url);
        PD_EXPECT_INT(r.status, 200, want[i].url);
        PD_EXPECT(strncmp(r.content_type, want[i].type, strlen(want[i].type)) == 0, "GET %s: type %s, want %s",
                  want[i].url, r.content_type, want[i].type);
        PD_EXPECT(r.len == f->size && memcmp(r.body, f->data, f->size) == 0,
                  "GET %s: %zu bytes, not the %zu embedded ones", want[i].url, r.len, f->size);
        pd_http_reply_free(&r);
    }

    /* The page loads its script and style from the daemon and nothing from elsewhere. */
    const pd_embedded_file *html = pd_embedded_find("server/web/index.html");
    PD_EXPECT(html && strstr((const char *)html->data, "src=\"/app.js\"") &&
                  strstr((const char *)html->data, "href=\"/style.css\""),
              "index.html does not load /app.js and /style.css");
    PD_EXPECT(html && !strstr((const char *)html->data, "src=\"http") &&
                  !strstr((const char *)html->data, "href=\"http"),
              "index.html names an external resource");

    PD_EXPECT(pd_http(&d, "HEAD", "/", NULL, 0, NULL, &r) == 0, "HEAD /: no response");
    PD_EXPECT_INT(r.status, 200, "HEAD / status");
    pd_http_reply_free(&r);
    PD_EXPECT(pd_http(&d, "POST", "/", "x", 1, NULL, &r) == 0, "POST /: no response");
    PD_EXPECT_INT(r.status, 405, "POST / status");
    pd_http_reply_free(&r);
    PD_EXPECT(pd_http(&d, "GET", "/web/app.js", NULL, 0, NULL, &r) == 0, "GET /web/app.js: no response");
    PD_EXPECT_INT(r.status, 404, "a path that is not a page file");
    pd_http_reply_free(&r);

    PD_EXPECT_INT(pd_daemon_stop(&d, 0), 0, "exit status after SIGTERM");
    pd_daemon_cleanup(&d);
}
