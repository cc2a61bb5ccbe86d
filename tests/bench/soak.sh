#!/bin/sh
# soak.sh — make soak: SOAK_SECONDS (default 600) of mixed load in 60 s wrk segments (100 connections;
# 80% cached hits, 12% interpolations, 5% misses over a bounded set of 200 points, 3% map GETs), sampling
# the daemon's RSS and open file descriptors after each segment and again once the load has stopped.
# Memory must stay flat: the last segment's RSS within 10% (+ 4 MiB) of the second's (the first warms up
# connections, caches and SQLite's page cache); fds back within 8 of the idle baseline at the end.
# Usage: soak.sh BUILD_DIR SECONDS
set -u
B=${1:-build}
TOTAL=${2:-600}
SEG=60
[ "$TOTAL" -lt "$SEG" ] && SEG=$TOTAL
HERE=$(dirname "$0")
. "$HERE/common.sh"
ensure_wrk || { echo "soak: wrk not available"; exit 1; }
start_daemon "$B"
trap 'stop_daemon' EXIT
seed_map || exit 1
fd_idle=$(fds)
echo "soak: ${TOTAL} s in ${SEG} s segments; idle RSS $(rss_kib) KiB, fds $fd_idle"
echo "segment  rps     p99_ms  statuses                          rss_kib  fds"
n=0
rss2=0
rss_last=0
elapsed=0
bad=0
while [ "$elapsed" -lt "$TOTAL" ]; do
    n=$((n + 1))
    line=$(PD_MIX=80,12,5,3 PD_MISS_KEYS=200 wrk -t2 -c100 -d"${SEG}s" --timeout 10s -s "$HERE/load.lua" "$PD_URL" 2>&1 |
        grep '^RESULT')
    sleep 1
    rss=$(rss_kib)
    fd=$(fds)
    rps=$(echo "$line" | sed -n 's/.* rps=\([0-9]*\).*/\1/p')
    p99=$(echo "$line" | sed -n 's/.* p99_ms=\([0-9.]*\).*/\1/p')
    st=$(echo "$line" | sed -n 's/.*statuses=//p')
    printf "%-8s %-7s %-7s %-33s %-8s %s\n" "$n" "$rps" "$p99" "$st" "$rss" "$fd"
    echo "$st" | tr ',' '\n' | grep -vqE '^(200|202|503)=|^$' && bad=1
    echo "$line" | grep -q 'connect_err=0 read_err=0 write_err=0 timeouts=0' || bad=1
    [ "$n" -eq 2 ] && rss2=$rss
    rss_last=$rss
    elapsed=$((elapsed + SEG))
done
sleep 3
fd_end=$(fds)
echo "after the load: RSS $(rss_kib) KiB, fds $fd_end (idle baseline $fd_idle)"
ok=1
[ "$bad" -ne 0 ] && { echo "soak: FAIL: errors or unexpected statuses"; ok=0; }
if [ "$rss2" -gt 0 ] && [ "$rss_last" -gt $((rss2 + rss2 / 10 + 4096)) ]; then
    echo "soak: FAIL: memory grew from $rss2 KiB (segment 2) to $rss_last KiB"
    ok=0
fi
[ "$fd_end" -gt $((fd_idle + 8)) ] && { echo "soak: FAIL: fds $fd_idle -> $fd_end"; ok=0; }
[ "$ok" -eq 1 ] && echo "soak: ok (memory flat, no fd growth)"
[ "$ok" -eq 1 ]
