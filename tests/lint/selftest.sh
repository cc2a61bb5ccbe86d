#!/bin/sh
# The checks must be able to fail: each case below breaks one rule in a scratch copy of the sources and
# expects check.sh to refuse it with the right message; the last one asks the test runner for a suite that
# does not exist. Usage: selftest.sh BUILD_DIR (for BUILD_DIR/run_tests).
set -u
B=${1:-build}
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
FAILS=0
(cd "$ROOT" && tar cf - .clang-format include solver core server cli $(ls tests/*.[ch] tests/*/*.[ch])) | (cd "$T" && tar xf -)

# expect_refused NAME PATTERN FILE TEXT: append TEXT to FILE in the copy, check.sh must fail with PATTERN
expect_refused() {
    name=$1 pattern=$2 file=$3 text=$4
    cp "$T/$file" "$T/$file.orig"
    printf '%s\n' "$text" >>"$T/$file"
    out=$(sh "$HERE/check.sh" "$T" 2>&1)
    rc=$?
    mv "$T/$file.orig" "$T/$file"
    if [ $rc -ne 0 ] && echo "$out" | grep -q "$pattern"; then
        echo "ok   selftest.$name"
    else
        echo "FAIL selftest.$name: check.sh exited $rc, wanted 1 with '$pattern'; it said:"
        echo "$out" | sed 's/^/    /'
        FAILS=$((FAILS + 1))
    fi
}

out=$(sh "$HERE/check.sh" "$T" 2>&1) || {
    echo "FAIL selftest.copy_is_clean: the unmodified copy does not pass:"
    echo "$out" | sed 's/^/    /'
    exit 1
}
echo "ok   selftest.copy_is_clean"
expect_refused misformatted_line "^format: core/grid.c" core/grid.c 'static int   selftest_misformatted ;'
expect_refused sqlite_in_server "^sqlite: server/routes.c" server/routes.c '
static int selftest_sql(void)
{
    return sqlite3_exec(NULL, "SELECT 1", NULL, NULL, NULL);
}'
expect_refused mhd_in_core "^mhd: core/memo.c" core/memo.c '
static int selftest_mhd(void)
{
    return MHD_YES;
}'
expect_refused mhd_in_pool "^pool: server/pool.c" server/pool.c '
static void selftest_resume(struct MHD_Connection *c)
{
    MHD_resume_connection(c);
}'
expect_refused http_include_in_waiter "^pool: server/waiter.c" server/waiter.c '#include "http.h"'
expect_refused server_include_in_cli "^layers: cli/cmd_merge.c:.*server.h" cli/cmd_merge.c '#include "server.h"'
expect_refused core_include_in_solver "^layers: solver/psd.c:.*cache.h" solver/psd.c '#include "cache.h"'
expect_refused climbing_include "^layers: core/grid.c:.*climbs" core/grid.c '#include "../server/http.h"'
expect_refused suite_not_named_after_file "^suites: tests/unit/test_grid.c.*'grid'" tests/unit/test_grid.c '
PD_TEST(deploy, selftest)
{
}'

if [ -x "$B/run_tests" ]; then
    out=$("$B/run_tests" no_such_suite_selftest 2>&1)
    rc=$?
    if [ $rc -ne 0 ] && echo "$out" | grep -q "no test matches 'no_such_suite_selftest'"; then
        echo "ok   selftest.runner_refuses_a_filter_matching_nothing"
    else
        echo "FAIL selftest.runner_refuses_a_filter_matching_nothing: exit $rc: $out"
        FAILS=$((FAILS + 1))
    fi
else
    echo "FAIL selftest.runner_refuses_a_filter_matching_nothing: no $B/run_tests (make all)"
    FAILS=$((FAILS + 1))
fi
[ $FAILS -eq 0 ] && echo "selftest: every check refuses what it should" || echo "selftest: $FAILS case(s) not refused"
[ $FAILS -eq 0 ]
