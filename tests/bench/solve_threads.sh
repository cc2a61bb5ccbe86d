#!/bin/sh
# solve_threads.sh — wall time of one interactive miss on an idle daemon, borrowing the idle workers
# (polydepd default, 2 workers) against one thread (--solve-threads 1), in one run on the same machine:
# two daemons on fresh databases (standard mesh, no precompute), N misses to each in turn (Cu 30 um at
# 300, 301, ... m/s: each a new key), the wall time of each request (curl time_total), the median of each and
# of the pairwise ratios. Usage: solve_threads.sh BUILD_DIR [N] (default 7).
set -eu
B=${1:-build}
N=${2:-7}
W=$(mktemp -d /tmp/pd-solve-threads-XXXXXX)
P1=""
P2=""
cleanup() {
    [ -n "$P1" ] && kill "$P1" 2>/dev/null || true
    [ -n "$P2" ] && kill "$P2" 2>/dev/null || true
    wait 2>/dev/null || true
    rm -rf "$W"
}
trap cleanup EXIT INT TERM

# start NAME ARGS...: a daemon on a free port, its pid in $W/NAME.pid, its port in $W/NAME.port
start() {
    name=$1
    shift
    "$B/polydepd" --listen 127.0.0.1:0 --db "$W/$name.db" --port-file "$W/$name.port" --mesh standard \
        --workers 2 --no-precompute --no-finer-precompute --job-rate 0 "$@" 2>"$W/$name.log" &
    echo $! >"$W/$name.pid"
}
start one --solve-threads 1
start two
P1=$(cat "$W/one.pid")
P2=$(cat "$W/two.pid")
for _ in $(seq 100); do [ -s "$W/one.port" ] && [ -s "$W/two.port" ] && break; sleep 0.1; done

miss() { # miss PORT VELOCITY: wall seconds of one auto miss, solved while the request waits
    curl -sf -o "$W/answer.json" -w '%{time_total}' -XPOST -H 'Content-Type: application/json' \
        -d "{\"substrate\":\"pa6\",\"particle\":{\"material\":\"Cu\"},\"diameter_um\":30,\"velocity_m_s\":$2,\"wait_s\":60}" \
        "http://127.0.0.1:$1/v1/predict"
    grep -q '"source":"solver"' "$W/answer.json" || { echo "bench: the miss was not solved" >&2; exit 1; }
}
echo "--- one miss on an idle 2-worker daemon (standard mesh), wall s: 1 thread / borrowing (2 threads)"
i=0
while [ "$i" -lt "$N" ]; do
    v=$((300 + i))
    a=$(miss "$(cat "$W/one.port")" "$v")
    b=$(miss "$(cat "$W/two.port")" "$v")
    echo "$a $b" | awk '{printf "  %6.3f s / %6.3f s  ratio 2/1 %.3f\n", $1, $2, $2 / $1}'
    i=$((i + 1))
done | tee "$W/t.txt"
m=$(((N + 1) / 2))
printf '  median: 1 thread %s s, 2 threads %s s, ratio %s\n' "$(awk '{print $1}' "$W/t.txt" | sort -n | sed -n "${m}p")" \
    "$(awk '{print $4}' "$W/t.txt" | sort -n | sed -n "${m}p")" "$(awk '{print $8}' "$W/t.txt" | sort -n | sed -n "${m}p")"
grep -c 'msg=solve .*threads=2' "$W/two.log" | awk -v n="$N" '{printf "  solves on 2 threads: %d of %d\n", $1, n}'
