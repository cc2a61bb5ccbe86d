/* web.h — the static web page (server/web/: index.html, app.js, style.css) compiled into the binary. */
#ifndef PD_WEB_H
#define PD_WEB_H
#include "http.h"

/* GET / , /app.js, /style.css: answer the embedded file with its content type, an ETag and a strict
 * Content-Security-Policy (the page loads nothing from elsewhere); 404 for any other path. */
enum MHD_Result pd_web_get(pd_request *req);

#endif
