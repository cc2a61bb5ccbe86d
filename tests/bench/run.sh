#!/bin/sh
# Run the benchmarks (make bench). Usage: run.sh BUILD_DIR. Each helper appends its own bench_* below.
set -eu
B=${1:-build}
run() { # run NAME: one benchmark binary, if built
    if [ -x "$B/bench_$1" ]; then
        echo "=== bench_$1"
        "$B/bench_$1"
    else
        echo "=== bench_$1: not built (make all)"
    fi
}
run tnm
# Load (issue 8): wrk, 1000 connections, mixed hits/interpolations/misses; needs wrk (installed on demand).
echo "=== load (tests/bench/load.sh)"
sh "$(dirname "$0")/load.sh" "$B"
