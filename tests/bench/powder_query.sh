#!/bin/sh
# powder_query.sh — latency of a cached powder + process query (psd with the default nodes, a process,
# so one nozzle solve per node and one at the D50) against polydepd, wrk -t1 -c1, median of RUNS runs
# (docs/service.md, "Memos"). Usage: powder_query.sh BUILD_DIR. Needs wrk (tests/bench/service.sh installs it).
set -eu
B=${1:-build}
RUNS=${PD_BENCH_RUNS:-3}
DUR=${PD_BENCH_DURATION:-4s}
W=$(mktemp -d /tmp/pd-bench-powder-XXXXXX)
DPID=""
cleanup() {
    [ -n "$DPID" ] && kill "$DPID" 2>/dev/null || true
    wait 2>/dev/null || true
    rm -rf "$W"
}
trap cleanup EXIT INT TERM
"$B/polydepd" --listen 127.0.0.1:0 --db "$W/pd.db" --port-file "$W/port" --mesh coarse --no-precompute \
    2> "$W/polydepd.log" &
DPID=$!
for _ in $(seq 100); do [ -s "$W/port" ] && break; sleep 0.1; done
PORT=$(cat "$W/port")
BODY='{"substrate":"pa6","particle":{"material":"Cu"},"psd":{"d50_um":30,"gsd":1.3},"process":{"pressure_mpa":0.7}}'
curl -sf -XPOST -H 'Content-Type: application/json' -d "${BODY%?},\"wait_s\":60}" \
    "http://127.0.0.1:$PORT/v1/predict" > /dev/null
curl -sf -XPOST -H 'Content-Type: application/json' -d "$BODY" "http://127.0.0.1:$PORT/v1/predict" > "$W/ans.json"
grep -q '"source":"cache"' "$W/ans.json" || { echo "bench: the powder query is not cached"; exit 1; }
cat > "$W/post.lua" <<LUA
wrk.method = "POST"
wrk.body = '$BODY'
wrk.headers["Content-Type"] = "application/json"
LUA
all=""
for _ in $(seq "$RUNS"); do
    wrk -t1 -c1 -d"$DUR" --latency -s "$W/post.lua" "http://127.0.0.1:$PORT/v1/predict" > "$W/wrk.out"
    all="$all $(awk '$1=="50%" {print $2}' "$W/wrk.out")"
done
echo "cached powder + process query, one connection: p50 per run:$all (median of $RUNS: $(echo "$all" |
    tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'))"
