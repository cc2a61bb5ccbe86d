#!/bin/sh
# Run every test runner (normal build, sanitizer build, and the browser test when present) and end with
# one total line "total: N passed, N failed". Usage: run_all.sh BUILD_DIR ASAN_BUILD_DIR
set -u
B=${1:-build}
A=${2:-build-asan}
TOTAL_P=0
TOTAL_F=0
LOG=$(mktemp)
REC=$(mktemp) # every HTTP response the API tests receive, for the contract check below
trap 'rm -f "$LOG" "$REC"' EXIT

run() { # run LABEL CMD...: run one runner, add its closing line to the totals
    label=$1
    shift
    echo "=== $label"
    "$@" 2>&1 | tee "$LOG"
    line=$(grep -E '^[0-9]+ passed, [0-9]+ failed' "$LOG" | tail -n 1)
    if [ -z "$line" ]; then
        echo "=== $label: no summary line (crashed?)"
        TOTAL_F=$((TOTAL_F + 1))
        return
    fi
    p=$(echo "$line" | sed -E 's/^([0-9]+) passed.*/\1/')
    f=$(echo "$line" | sed -E 's/^[0-9]+ passed, ([0-9]+) failed.*/\1/')
    TOTAL_P=$((TOTAL_P + p))
    TOTAL_F=$((TOTAL_F + f))
}

PD_TEST_RECORD=$REC run "unit, verification and API tests ($B)" "$B/run_tests"
# The OpenAPI document: redocly lint clean, and every response recorded above valid against it (ajv).
run "contract: schema/openapi.json against the responses" sh tests/contract/run.sh "$REC"
# ASan/UBSan: the same suite; leak detection on, any report fails the run.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:halt_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    PD_TEST_SANITIZER=1 run "same suite under -fsanitize=address,undefined ($A)" "$A/run_tests"
# libFuzzer targets (make fuzz-build): each a few seconds on its seed corpus, one "test" per target.
if ls build-fuzz/fuzz_* >/dev/null 2>&1; then
    run "fuzz targets, ${PD_FUZZ_TEST_SECONDS:-4} s each (build-fuzz)" sh tests/fuzz/run.sh build-fuzz "${PD_FUZZ_TEST_SECONDS:-4}"
fi
if [ -f tests/browser/run.sh ]; then
    run "browser tests (headless Chromium)" sh tests/browser/run.sh "$B"
fi
echo "total: $TOTAL_P passed, $TOTAL_F failed"
[ "$TOTAL_F" -eq 0 ]
