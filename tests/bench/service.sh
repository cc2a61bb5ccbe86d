#!/bin/sh
# service.sh — polydepd's cached answers against nginx serving the same bytes from a file, same wrk
# settings, same run (docs/service.md, "Benchmark"). Usage: service.sh BUILD_DIR
# Installs wrk and nginx only if missing (bench-deps, not part of tests/deps.sh).
set -eu
B=${1:-build}
THREADS=${PD_BENCH_THREADS:-2}
CONNS=${PD_BENCH_CONNS:-32}
DUR=${PD_BENCH_DURATION:-8s}
RUNS=${PD_BENCH_RUNS:-3}

bench_deps() {
    missing=""
    for p in wrk nginx; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
    done
    [ -z "$missing" ] && return 0
    echo "bench-deps: installing$missing"
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
}
bench_deps

W=$(mktemp -d /tmp/pd-bench-XXXXXX)
DPID=""
NPID=""
cleanup() {
    [ -n "$DPID" ] && kill "$DPID" 2>/dev/null || true
    [ -n "$NPID" ] && kill "$NPID" 2>/dev/null || true
    wait 2>/dev/null || true
    rm -rf "$W"
}
trap cleanup EXIT INT TERM

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# --- the daemon, with one cached point and a cached 9 x 9 map row at 300 m/s (coarse mesh) ---
echo "bench-token-0123456789abcdef" > "$W/token"
"$B/polydepd" --listen 127.0.0.1:0 --db "$W/pd.db" --port-file "$W/port" --mesh coarse --no-precompute \
    --token-file "$W/token" 2> "$W/polydepd.log" &
DPID=$!
for _ in $(seq 100); do [ -s "$W/port" ] && break; sleep 0.1; done
DPORT=$(cat "$W/port")
BODY='{"substrate":"pa6","particle":{"material":"Cu"},"diameter_um":30,"velocity_m_s":300}'
curl -sf -XPOST -H 'Content-Type: application/json' -d "${BODY%?},\"wait_s\":60}" \
    "http://127.0.0.1:$DPORT/v1/predict" > /dev/null
curl -sf -XPOST -H 'Content-Type: application/json' -d "$BODY" "http://127.0.0.1:$DPORT/v1/predict" > "$W/predict.json"
grep -q '"source":"cache"' "$W/predict.json" || { echo "bench: the point is not cached"; exit 1; }
# a small map (3 x 3) so the bench does not wait long; the GET reads its 9 cells from the cache
curl -sf -XPOST -H 'Content-Type: application/json' -H "Authorization: Bearer $(cat "$W/token")" \
    -d '{"substrate":"pa6","velocities_m_s":[300],"densities_g_cm3":[4,7,10],"diameters_um":[15,30,45]}' \
    "http://127.0.0.1:$DPORT/v1/maps" > "$W/mapjob.json"
for _ in $(seq 600); do
    curl -sf "http://127.0.0.1:$DPORT/v1/maps/pa6?velocity_m_s=300" > "$W/map.json"
    grep -q '"missing":0' "$W/map.json" && break
    sleep 0.2
done
grep -q '"missing":0' "$W/map.json" || { echo "bench: the map did not finish"; exit 1; }

# --- nginx serving the same bytes ---
NPORT=$(free_port)
mkdir -p "$W/www/v1/maps" "$W/nginx"
cp "$W/predict.json" "$W/www/v1/predict"
cp "$W/map.json" "$W/www/v1/maps/pa6"
chmod 755 "$W" "$W/www" "$W/www/v1" "$W/www/v1/maps"
chmod 644 "$W/www/v1/predict" "$W/www/v1/maps/pa6"
cat > "$W/nginx/nginx.conf" <<NGX
worker_processes 2;
pid $W/nginx/nginx.pid;
error_log $W/nginx/error.log;
events { worker_connections 1024; }
http {
    access_log $W/nginx/access.log;
    default_type application/json;
    client_body_temp_path $W/nginx/body;
    proxy_temp_path $W/nginx/proxy;
    fastcgi_temp_path $W/nginx/fastcgi;
    uwsgi_temp_path $W/nginx/uwsgi;
    scgi_temp_path $W/nginx/scgi;
    server {
        listen 127.0.0.1:$NPORT;
        root $W/www;
        location / { error_page 405 =200 \$uri; }
    }
}
NGX
nginx -c "$W/nginx/nginx.conf" -g 'daemon off;' &
NPID=$!
sleep 0.5
curl -sf -XPOST -d "$BODY" "http://127.0.0.1:$NPORT/v1/predict" | cmp -s - "$W/predict.json" ||
    { echo "bench: nginx does not serve the same predict bytes"; cat "$W/nginx/error.log"; curl -s -i -XPOST -d "$BODY" "http://127.0.0.1:$NPORT/v1/predict" | head -5; exit 1; }

cat > "$W/post.lua" <<LUA
wrk.method = "POST"
wrk.body = '$BODY'
wrk.headers["Content-Type"] = "application/json"
LUA

# rps LABEL URL [SCRIPT]: median requests/s of RUNS wrk runs, with the last run's latency percentiles
rps() {
    label=$1 url=$2 script=${3:-}
    all=""
    for _ in $(seq "$RUNS"); do
        if [ -n "$script" ]; then wrk -t"$THREADS" -c"$CONNS" -d"$DUR" --latency -s "$script" "$url" > "$W/wrk.out"
        else wrk -t"$THREADS" -c"$CONNS" -d"$DUR" --latency "$url" > "$W/wrk.out"; fi
        all="$all $(awk '/Requests\/sec/ {print $2}' "$W/wrk.out")"
    done
    med=$(echo "$all" | tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
    p50=$(awk '$1=="50%" {print $2}' "$W/wrk.out"); p99=$(awk '$1=="99%" {print $2}' "$W/wrk.out")
    errs=$(awk '/Non-2xx|Socket errors/ {print}' "$W/wrk.out" | tr '\n' ' ')
    printf '%-34s median %10s req/s (runs:%s)  p50 %s  p99 %s %s\n' "$label" "$med" "$all" "$p50" "$p99" "$errs"
    eval "RPS_$4=$med"
}

rss_kb() { awk '/VmRSS/ {print $2}' "/proc/$DPID/status"; }
echo "=== service bench: wrk -t$THREADS -c$CONNS -d$DUR, median of $RUNS runs, one machine (loopback)"
RSS0=$(rss_kb)
rps "polydepd POST /v1/predict (cached)" "http://127.0.0.1:$DPORT/v1/predict" "$W/post.lua" dpost
RSS1=$(rss_kb)
rps "nginx    same bytes (file)" "http://127.0.0.1:$NPORT/v1/predict" "$W/post.lua" npost
rps "polydepd GET /v1/maps/pa6 (cached)" "http://127.0.0.1:$DPORT/v1/maps/pa6?velocity_m_s=300" "" dmap
RSS2=$(rss_kb)
rps "nginx    same bytes (file)" "http://127.0.0.1:$NPORT/v1/maps/pa6" "" nmap
HWM=$(awk '/VmHWM/ {print $2}' "/proc/$DPID/status")
awk -v a="$RPS_dpost" -v b="$RPS_npost" -v c="$RPS_dmap" -v d="$RPS_nmap" 'BEGIN {
    printf "ratio polydepd/nginx: predict %.2f, map %.2f\n", a / b, c / d }'
echo "polydepd RSS: idle ${RSS0} kB, after predict load ${RSS1} kB, after map load ${RSS2} kB, peak ${HWM} kB"
echo "bytes: predict $(wc -c < "$W/predict.json"), map $(wc -c < "$W/map.json")"
