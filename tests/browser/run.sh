#!/bin/sh
# Browser tests of the web page: start the real polydepd on a free loopback port with a scratch database,
# drive Debian's Chromium headless through playwright-core (no browser download), print one closing line
# "N passed, N failed". Usage: tests/browser/run.sh [BUILD_DIR]   (called by tests/run_all.sh)
# PD_SCREENSHOT=path also saves a screenshot of the page with a result there (docs/screenshot.png).
set -u
B=${1:-build}
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
case "$B" in /*) ;; *) B="$ROOT/$B" ;; esac
CHROMIUM=${PD_CHROMIUM:-/usr/bin/chromium}

fail() { echo "browser: $1"; echo "0 passed, 1 failed"; exit 1; }
command -v node >/dev/null 2>&1 || fail "node not found; 'make deps' installs nodejs and npm"
[ -x "$CHROMIUM" ] || fail "$CHROMIUM not found; 'make deps' installs Debian's chromium"
[ -x "$B/polydepd" ] || fail "$B/polydepd not built; run 'make'"
# playwright-core from the committed lock file; offline-tolerant: an existing node_modules is used as is.
if [ ! -f "$HERE/node_modules/playwright-core/package.json" ]; then
    (cd "$HERE" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) ||
        fail "npm ci failed and tests/browser/node_modules has no playwright-core"
fi

TMP=$(mktemp -d /tmp/pd-browser-XXXXXX)
# Extra daemon flags (for example a coarse mesh) come from the test's own list, so a solve stays short.
# shellcheck disable=SC2046
"$B/polydepd" --listen 127.0.0.1:0 --db "$TMP/polydep.db" --port-file "$TMP/port" \
    $(sh "$HERE/daemon_flags.sh" "$B/polydepd") 2>"$TMP/polydepd.log" &
PID=$!
cleanup() {
    kill "$PID" 2>/dev/null && wait "$PID" 2>/dev/null
    rm -rf "$TMP"
}
trap cleanup EXIT INT TERM

PORT=""
i=0
while [ $i -lt 150 ]; do # up to 15 s (sanitizer builds start slowly)
    [ -s "$TMP/port" ] && PORT=$(cat "$TMP/port") && curl -fs "http://127.0.0.1:$PORT/healthz" >/dev/null 2>&1 && break
    kill -0 "$PID" 2>/dev/null || break
    PORT=""
    sleep 0.1
    i=$((i + 1))
done
if [ -z "$PORT" ]; then
    echo "browser: polydepd did not come up; its log:"
    tail -n 20 "$TMP/polydepd.log"
    echo "0 passed, 1 failed"
    exit 1
fi

PD_CHROMIUM="$CHROMIUM" node "$HERE/test.mjs" "http://127.0.0.1:$PORT" "$TMP"
rc=$?
if [ $rc -ne 0 ]; then
    echo "browser: last lines of the daemon log:"
    tail -n 15 "$TMP/polydepd.log"
fi
exit $rc
