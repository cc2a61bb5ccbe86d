#!/bin/sh
# vs_baseline.sh BUILD_DIR [REV] — the solver against a baseline revision (default d973092, the solver before
# the fast TNM update of issue 17), in one run on the same machine:
#   1. builds the baseline's solver library from `git archive REV` in a scratch directory and links THIS tree's
#      tests/bench/tnm.c and tests/bench/impact.c against it;
#   2. TNM update: both bench_tnm binaries in turn (A B A B A B), the pa6 axisymmetric flowing figure;
#   3. the standard impact case (Cu 30 um on PA6, 300 m/s): both binaries in turn, 5 pairs, CPU seconds each,
#      the median of the pairwise ratios;
#   4. eta at the 27 points of the 3 x 3 x 3 sub-grid (bench_impact --grid) with both, the largest |d eta|
#      (the goal: <= 1e-3). The two builds run side by side (two processes).
#      Before issue 10 the baseline had only the erosion method: against d973092 this compares ALE with erosion
#      (|d eta| ~0.1 is the method, not a change); the eta check of a change is against the revision before it.
# Needs git, cc and the build's libraries (gsl). Takes about 3 x the time of 27 + 13 standard impacts.
set -eu
B=${1:-build}
REV=${2:-d973092}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
W=$(mktemp -d /tmp/pd-vs-baseline-XXXXXX)
trap 'rm -rf "$W"' EXIT
echo "baseline: $REV ($(git -C "$ROOT" log -1 --format=%h "$REV")), scratch $W"
mkdir -p "$W/src"
git -C "$ROOT" archive "$REV" | tar -x -C "$W/src"
make -s -C "$W/src" -j2 build/libpolydep.a >/dev/null
LIBS="$(pkg-config --libs gsl) -lpthread -lm"
# bench_impact's --sweep uses the method switch (issue 10) that an older baseline lacks: the baseline's copy
# leaves that function and its call out (--once and --grid use the API both have)
cp "$ROOT/tests/bench/tnm.c" "$W/tnm.c"
awk '/^static int sweep\(/ { skip = 1 } skip && /^}/ { skip = 0; next } !skip' "$ROOT/tests/bench/impact.c" |
    grep -v 'return sweep(argv' >"$W/impact.c"
for b in tnm impact; do
    # shellcheck disable=SC2086
    cc -std=c11 -O2 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -I"$W/src/include" -o "$W/bench_${b}_base" \
        "$W/$b.c" "$W/src/build/libpolydep.a" $LIBS
done
NEW_TNM="$B/bench_tnm"
NEW_IMP="$B/bench_impact"
BASE_TNM="$W/bench_tnm_base"
BASE_IMP="$W/bench_impact_base"

axi_ns() { "$1" | sed -n 's/.*flowing).*pa6: *axisymmetric *\([0-9]*\) ns.*/\1/p'; }
echo "--- TNM update, pa6 axisymmetric flowing (bench_tnm), ns, new / baseline, in turn"
for i in 1 2 3; do
    a=$(axi_ns "$NEW_TNM")
    b=$(axi_ns "$BASE_TNM")
    echo "$a $b" | awk '{printf "  %6d ns / %6d ns  ratio %.3f\n", $1, $2, $1 / $2}'
done | tee "$W/tnm.txt"
awk '{print $7}' "$W/tnm.txt" | sort -n | sed -n 2p | awk '{printf "  median ratio %.3f\n", $1}'

cpu_of() { "$1" --once | awk '{print $2}'; }
echo "--- standard impact case, CPU s, new / baseline, in turn"
for i in 1 2 3 4 5; do
    a=$(cpu_of "$NEW_IMP")
    b=$(cpu_of "$BASE_IMP")
    echo "$a $b" | awk '{printf "  %7.3f s / %7.3f s  ratio %.3f\n", $1, $2, $1 / $2}'
done | tee "$W/imp.txt"
awk '{print $7}' "$W/imp.txt" | sort -n | sed -n 3p | awk '{printf "  median ratio %.3f (goal <= 0.333)\n", $1}'

echo "--- eta at the 27 points of the 3 x 3 x 3 sub-grid (standard mesh), new vs baseline"
"$NEW_IMP" --grid >"$W/eta_new.txt" &
pid=$!
"$BASE_IMP" --grid >"$W/eta_base.txt"
wait "$pid"
paste "$W/eta_new.txt" "$W/eta_base.txt" | awk '
    { d = $4 - $8; if (d < 0) d = -d; if (d > m) { m = d; at = $1 " g/cm3 " $2 " um " $3 " m/s" } n++ }
    END { printf "  %d points, largest |d eta| %.2e at %s (goal <= 1e-3)\n", n, m, at; exit (n == 27 && m <= 1e-3) ? 0 : 1 }'
