#!/bin/sh
# Run every libFuzzer target in BUILD_DIR for SECONDS each on its seed corpus (tests/fuzz/corpus/NAME,
# read-only; new inputs go to a scratch folder), after replaying its regression inputs
# (tests/fuzz/regress/NAME/*, inputs that once crashed). One "test" per target; ends with
# "N passed, N failed". Crash inputs are kept in BUILD_DIR/fuzz-artifacts/NAME/.
# Usage: run.sh BUILD_DIR SECONDS [CORPUS_ROOT]    (make test: 4 s each; make fuzz: FUZZ_SECONDS)
set -u
B=${1:-build-fuzz}
SECS=${2:-4}
ROOT=${3:-tests/fuzz/corpus}
REG=tests/fuzz/regress
P=0
F=0
SCRATCH=$(mktemp -d /tmp/pd-fuzz-XXXXXX)
trap 'rm -rf "$SCRATCH"' EXIT
dict_for() { # -dict=FILE when tests/fuzz/NAME.dict exists
    [ -f "tests/fuzz/$1.dict" ] && echo "-dict=tests/fuzz/$1.dict"
}
for bin in "$B"/fuzz_*; do
    [ -x "$bin" ] || continue
    name=${bin##*/fuzz_}
    log="$SCRATCH/$name.log"
    art="$B/fuzz-artifacts/$name"
    mkdir -p "$SCRATCH/$name" "$art"
    # the HTTP target's in-process server logs every request on stderr: mute it (reports still appear)
    extra=""
    case "$name" in http_request | calib_csv) extra="-close_fd_mask=2" ;; esac
    ok=1
    echo "run  fuzz.$name"
    if [ -d "$REG/$name" ] && [ -n "$(ls "$REG/$name" 2>/dev/null)" ]; then
        # shellcheck disable=SC2086
        if ! "$bin" $extra "$REG/$name"/* >"$log" 2>&1; then
            echo "    regression input crashes again:"; grep -aE "ERROR|SUMMARY|Running" "$log" | head -n 5
            ok=0
        fi
    fi
    if [ $ok -eq 1 ]; then
        # shellcheck disable=SC2086
        "$bin" $extra -max_total_time="$SECS" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
            $(dict_for "$name") -artifact_prefix="$art/" "$SCRATCH/$name" "$ROOT/$name" >"$log" 2>&1 ||
            ok=0
    fi
    done_line=$(grep -a "DONE" "$log" | tail -n 1)
    execs=$(grep -a "stat::number_of_executed_units" "$log" | sed 's/.*: *//')
    speed=$(grep -a "stat::average_exec_per_sec" "$log" | sed 's/.*: *//')
    cov=$(echo "$done_line" | sed -nE 's/.*cov: ([0-9]+) ft: ([0-9]+) corp: ([0-9]+).*/\1 edges, \2 features, corpus \3/p')
    if [ $ok -eq 1 ]; then
        echo "ok   fuzz.$name (${SECS} s: ${execs:-?} execs, ${speed:-?} exec/s, ${cov:-?})"
        P=$((P + 1))
    else
        echo "FAIL fuzz.$name — input kept in $art/:"
        grep -aE "ERROR|SUMMARY|Test unit written|==[0-9]+==" "$log" | head -n 8
        F=$((F + 1))
    fi
done
echo "$P passed, $F failed"
[ "$F" -eq 0 ]
