#!/bin/sh
# map_vs_baseline.sh BUILD_DIR [REV] [GRID] — `polydep map` of this tree against `polydep map` of a baseline
# revision (default d973092: the solver and the one-thread map before issue 17), in one run on one machine.
#   1. builds the baseline's whole tree (`git archive REV`) in a scratch directory, its polydep binary;
#   2. the baseline's map of GRID (default: the seed paper's Fig. 5 map, 9 densities x 9 diameters x 3
#      velocities = 243 points, standard mesh, PA6) into a fresh file, then this tree's map of the same grid
#      with its default threads (one per online processor); wall and CPU seconds of each, and the ratio;
#   3. eta of every point of the two files side by side (sqlite3), the largest |d eta| (informative only:
#      against d973092 it compares ALE with erosion; see vs_baseline.sh).
# Run it on an idle machine: it measures wall time. The full map takes the baseline about 10 minutes.
set -eu
B=${1:-build}
REV=${2:-d973092}
GRID=${3:-'rho=2.95:10.95:1;d=10:50:5;v=200,300,400'}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
W=$(mktemp -d /tmp/pd-map-vs-XXXXXX)
trap 'rm -rf "$W"' EXIT
echo "baseline: $REV ($(git -C "$ROOT" log -1 --format=%h "$REV")), grid '$GRID', scratch $W"
mkdir -p "$W/src"
git -C "$ROOT" archive "$REV" | tar -x -C "$W/src"
make -s -C "$W/src" -j2 build/polydep >/dev/null
# run NAME BINARY: one map into $W/NAME.db; appends "NAME wall_s cpu_s" to $W/times.txt (the CPU of the map
# process and its threads: user + system of the waited-for children of this shell, from /proc)
ticks() { awk '{print $16 + $17}' /proc/$$/stat; }
run() {
    t0=$(date +%s.%N)
    c0=$(ticks)
    "$2" map --substrate pa6 --grid "$GRID" --out "$W/$1.db" --quiet >/dev/null
    t1=$(date +%s.%N)
    c1=$(ticks)
    echo "$1 $t0 $t1 $c0 $c1 $(getconf CLK_TCK)" | awk '{printf "%s %.1f %.1f\n", $1, $3 - $2, ($5 - $4) / $6}' \
        >>"$W/times.txt"
    tail -n 1 "$W/times.txt" | awk '{printf "  %-4s %7.1f s wall %7.1f s CPU\n", $1, $2, $3}'
}
run base "$W/src/build/polydep"
run new "$B/polydep"
awk '{w[$1] = $2; c[$1] = $3}
     END { printf "  wall new / baseline %.3f (goal <= 0.167), CPU new / baseline %.3f\n", w["new"] / w["base"],
           c["new"] / c["base"] }' "$W/times.txt"
q='SELECT printf("%d %d %d %.9f", density_kg_m3, diameter_nm, velocity_m_s, eta) FROM results ORDER BY density_kg_m3, diameter_nm, velocity_m_s;'
if command -v sqlite3 >/dev/null 2>&1 && sqlite3 "$W/base.db" "$q" >"$W/base.txt" 2>/dev/null &&
    sqlite3 "$W/new.db" "$q" >"$W/new.txt" 2>/dev/null; then
    paste -d' ' "$W/base.txt" "$W/new.txt" | awk '
        { d = $4 - $8; if (d < 0) d = -d; if (d > m) m = d; n++ }
        END { printf "  %d points in both, largest |d eta| %.2e (ALE against erosion if REV is d973092)\n", n, m }'
fi
