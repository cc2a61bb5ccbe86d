#!/bin/sh
# Browser tests of the web page: start the real polydepd on a free loopback port with a scratch database,
# drive Debian's Chromium headless through playwright-core (no browser download), print one closing line
# "N passed, N failed". Usage: tests/browser/run.sh [BUILD_DIR]   (called by tests/run_all.sh)
# PD_SCREENSHOT=path also saves a screenshot of the page with a result there (docs/screenshot.png),
# PD_FIREFOX_SCREENSHOT=path the same page in Firefox.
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
if [ ! -f "$HERE/node_modules/playwright-core/package.json" ] || [ ! -f "$HERE/node_modules/axe-core/axe.min.js" ]; then
    (cd "$HERE" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) ||
        fail "npm ci failed and tests/browser/node_modules has no playwright-core"
fi

TMP=$(mktemp -d /tmp/pd-browser-XXXXXX)
# Extra daemon flags (for example a coarse mesh) come from the test's own list, so a solve stays short.
# shellcheck disable=SC2046
# A token for POST /v1/maps: the test seeds its map as a precomputed grid (interpolation uses only those).
PD_TOKEN=browser-test-token-0123456789
export PD_TOKEN
POLYDEP_TOKEN=$PD_TOKEN "$B/polydepd" --listen 127.0.0.1:0 --db "$TMP/polydep.db" --port-file "$TMP/port" \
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

# Chromium (playwright-core), then Firefox (WebDriver BiDi) when firefox-esr is installed; one total line.
LOG="$TMP/tests.log"
summary_or_fail() { # NAME: a runner that died before its summary line counts as one failure
    grep -qE "^$1: [0-9]+ passed, [0-9]+ failed" "$LOG" || echo "$1: 0 passed, 1 failed" | tee -a "$LOG"
}
PD_CHROMIUM="$CHROMIUM" node "$HERE/test.mjs" "http://127.0.0.1:$PORT" "$TMP" | tee "$LOG"
summary_or_fail chromium
FIREFOX=${PD_FIREFOX:-/usr/bin/firefox-esr}
if [ -x "$FIREFOX" ]; then
    # WebSocket is global from Node.js 22, behind a flag in 20, absent in 18.
    has_ws='process.exit(typeof WebSocket === "function" ? 0 : 1)'
    if node -e "$has_ws" 2>/dev/null; then WS="--no-warnings"
    elif node --experimental-websocket -e "$has_ws" 2>/dev/null; then WS="--experimental-websocket --no-warnings"
    else WS=""; fi
    if [ -n "$WS" ]; then
        # shellcheck disable=SC2086
        PD_FIREFOX="$FIREFOX" node $WS "$HERE/firefox.mjs" "http://127.0.0.1:$PORT" "$TMP" | tee -a "$LOG"
        summary_or_fail firefox
    else
        echo "SKIP firefox: this Node.js has no WebSocket client (needs 20 or newer)"
        echo "firefox: 0 passed, 0 failed, 1 skipped" >> "$LOG"
    fi
else
    echo "SKIP firefox: $FIREFOX not installed ('make deps' installs firefox-esr)"
    echo "firefox: 0 passed, 0 failed, 1 skipped" >> "$LOG"
fi
P=$(sed -nE 's/^([a-z]+: )?([0-9]+) passed, ([0-9]+) failed.*/\2/p' "$LOG" | awk '{s+=$1} END {print s+0}')
F=$(sed -nE 's/^([a-z]+: )?([0-9]+) passed, ([0-9]+) failed.*/\3/p' "$LOG" | awk '{s+=$1} END {print s+0}')
S=$(sed -nE 's/.* ([0-9]+) skipped$/\1/p' "$LOG" | awk '{s+=$1} END {print s+0}')
if [ "$F" -ne 0 ]; then
    echo "browser: last lines of the daemon log:"
    tail -n 15 "$TMP/polydepd.log"
fi
SUMMARY="$P passed, $F failed"
[ "$S" -ne 0 ] && SUMMARY="$SUMMARY, $S skipped"
echo "$SUMMARY"
[ "$F" -eq 0 ]
