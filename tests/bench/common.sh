# common.sh — shared by load.sh and soak.sh: install wrk (bench only), start polydepd on a fresh database
# with a small seeded map, sample its memory and open files. Sourced, not run.
ensure_wrk() {
    command -v wrk >/dev/null 2>&1 && return 0
    echo "bench: installing wrk (bench only, not needed by make test)"
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends wrk >/dev/null
}

# start_daemon BUILD_DIR EXTRA_ARGS...: sets PD_DIR, PD_PID, PD_PORT, PD_URL. --job-rate 0: the load comes from one
# address (loopback) standing for many clients, as --per-ip-limit is off by default for the same reason.
start_daemon() {
    b=$1
    shift
    PD_DIR=$(mktemp -d /tmp/pd-bench-XXXXXX)
    echo "bench-token-0123456789" > "$PD_DIR/token"
    ulimit -n 65536 2>/dev/null || ulimit -n 8192 2>/dev/null || true
    "$b/polydepd" --listen 127.0.0.1:0 --db "$PD_DIR/polydep.db" --port-file "$PD_DIR/port" --mesh coarse \
        --no-precompute --token-file "$PD_DIR/token" --conn-limit 4096 --job-rate 0 "$@" 2>"$PD_DIR/polydepd.log" &
    PD_PID=$!
    for _ in $(seq 1 100); do
        [ -s "$PD_DIR/port" ] && break
        sleep 0.1
    done
    PD_PORT=$(cat "$PD_DIR/port")
    PD_URL="http://127.0.0.1:$PD_PORT"
}

stop_daemon() {
    kill -TERM "$PD_PID" 2>/dev/null
    wait "$PD_PID" 2>/dev/null
    rm -rf "$PD_DIR"
}

# seed_map: 3 x 3 points at 300 m/s (coarse solves), waits until the job is done
seed_map() {
    loc=$(curl -s -D - -o /dev/null -H "Authorization: Bearer bench-token-0123456789" -H "Content-Type: application/json" \
        -d '{"substrate":"pa6","velocities_m_s":[300],"densities_g_cm3":[4,6,8],"diameters_um":[20,30,40]}' \
        "$PD_URL/v1/maps" | tr -d '\r' | sed -n 's/^Location: //Ip')
    for _ in $(seq 1 600); do
        curl -s "$PD_URL$loc" | grep -q '"state":"done"' && return 0
        sleep 0.2
    done
    echo "bench: the seed map did not finish" >&2
    return 1
}

rss_kib() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\).*/\1/p' "/proc/$PD_PID/status"; }
fds() { ls "/proc/$PD_PID/fd" 2>/dev/null | wc -l; }
