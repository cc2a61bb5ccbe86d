#!/bin/sh
# load.sh — bounded wrk run against polydepd (make bench): 1000 concurrent connections for LOAD_SECONDS
# (default 15) with a mix of cached hits (70%), interpolations (15%), misses (10%: queued solves, 202, or
# a deliberate 503 once the queue is full) and map GETs (5%). Prints requests/s, latency percentiles,
# answers by status, socket errors and the daemon's peak memory. Fails when anything other than
# 200/202/503 comes back or a socket error happens. Usage: load.sh BUILD_DIR
set -u
B=${1:-build}
SECS=${LOAD_SECONDS:-15}
CONNS=${LOAD_CONNECTIONS:-1000}
HERE=$(dirname "$0")
. "$HERE/common.sh"
ensure_wrk || { echo "=== load: wrk not available"; exit 1; }
start_daemon "$B"
trap 'stop_daemon' EXIT
seed_map || exit 1
rss0=$(rss_kib)
fd0=$(fds)
peak=$rss0
( while kill -0 "$PD_PID" 2>/dev/null; do rss_kib; sleep 0.5; done ) > "$PD_DIR/rss.txt" &
sampler=$!
out=$(wrk -t2 -c"$CONNS" -d"${SECS}s" --timeout 10s -s "$HERE/load.lua" "$PD_URL" 2>&1)
kill "$sampler" 2>/dev/null
peak=$(sort -n "$PD_DIR/rss.txt" | tail -n 1)
echo "$out" | grep -E "Requests/sec|Latency|Socket errors|Non-2xx"
line=$(echo "$out" | grep '^RESULT')
echo "$line"
echo "memory: RSS ${rss0} KiB before, peak ${peak} KiB under load; fds ${fd0} before, $(fds) after"
bad=$(echo "$line" | sed -n 's/.*statuses=//p' | tr ',' '\n' | grep -vE '^(200|202|503)=' | grep -c . || true)
errs=$(echo "$line" | sed -nE 's/.*connect_err=([0-9]+) read_err=([0-9]+) write_err=([0-9]+) timeouts=([0-9]+).*/\1 \2 \3 \4/p')
set -- $errs
if [ -z "$line" ] || [ "$bad" -ne 0 ] || [ "${1:-1}" -ne 0 ] || [ "${2:-1}" -ne 0 ] || [ "${3:-1}" -ne 0 ] || [ "${4:-1}" -ne 0 ]; then
    echo "load: FAIL (statuses other than 200/202/503, or socket errors)"
    exit 1
fi
echo "load: ok (no errors apart from deliberate 503s)"
