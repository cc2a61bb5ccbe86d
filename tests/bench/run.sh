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
# impact solver: standard case median of 5 on one core, then the paper's full map on 2 threads
if [ -x "$B/bench_impact" ]; then
    echo "=== bench_impact"
    "$B/bench_impact" --map 2
else
    echo "=== bench_impact: not built (make all)"
fi
# issue 17: one impact on 2 threads against 1 (wall ratio, eta bit-identical)
run impact_threads || echo "=== bench_impact_threads: failed, or eta differs between 1 and 2 threads"
# issue 17: one interactive miss on an idle 2-worker daemon, borrowing the idle worker against one thread
echo "=== solve threads (tests/bench/solve_threads.sh)"
sh tests/bench/solve_threads.sh "$B" || echo "=== solve threads bench failed"
# issue 17: TNM update and standard impact against the solver before the fast TNM (built here from git), and
# eta at the 27 points of the 3 x 3 x 3 sub-grid against it
echo "=== vs baseline (tests/bench/vs_baseline.sh)"
sh tests/bench/vs_baseline.sh "$B" || echo "=== vs baseline: failed or |d eta| above 1e-3"
# polydepd cached answers vs nginx serving the same bytes (wrk; installs wrk/nginx if missing)
echo "=== service (tests/bench/service.sh)"
sh tests/bench/service.sh "$B" || echo "=== service bench failed"
# Load (issue 8): wrk, 1000 connections, mixed hits/interpolations/misses; needs wrk (installed on demand).
echo "=== load (tests/bench/load.sh)"
sh "$(dirname "$0")/load.sh" "$B"
# a cached powder + process query (nozzle memo, docs/service.md "Memos")
echo "=== powder query (tests/bench/powder_query.sh)"
sh tests/bench/powder_query.sh "$B" || echo "=== powder query bench failed"
# issue 17: the paper's 243-point map with `polydep map` (default threads) against the baseline's one-thread
# `polydep map`, wall and CPU (about 15 minutes: the baseline's map alone is ~10)
echo "=== map vs baseline (tests/bench/map_vs_baseline.sh)"
sh tests/bench/map_vs_baseline.sh "$B" || echo "=== map vs baseline failed"
