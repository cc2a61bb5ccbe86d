#!/bin/sh
# make check: the rules that keep the house in order, each a few lines of grep over the sources
# (README.md, Layout). Usage: check.sh [ROOT] (default: the repository). Prints one line per
# breach and "check: N problem(s)" at the end; exits 1 if there is any.
#   format  every C file is clang-format clean (.clang-format, clang-format --dry-run -Werror)
#   layers  a quoted include names a file of its own layer or of a layer below
#           (solver: include/; core: + core/; server: + server/; cli: + cli/), never with "../"
#   sqlite  sqlite3_*, the sqlite3 type and <sqlite3.h> only in the store (STORE below)
#   mhd     MHD_ and <microhttpd.h> only in server/
#   pool    the worker pool (POOL below) knows no HTTP: no MHD_, no <microhttpd.h>, no "http.h"; a waiting
#           request reaches it only through the waiter's callbacks (server/waiter.h)
#   suites  tests/unit/test_X.c registers suite X only, tests/api/test_X.c suite api_X only
set -u
ROOT=${1:-.}
cd "$ROOT" || exit 2
CLANG_FORMAT=${CLANG_FORMAT:-clang-format}
# The store: the only files that speak SQL (cache.h and db.h name the sqlite3 type for the store's files).
STORE="core/cache.c core/cache.h core/db.c core/db.h core/jobs.c core/meta.c core/shard.c"
# The worker pool: single-flight table, waiters, threads and queues.
POOL="server/pool.c server/pool.h server/flight.c server/flight.h server/waiter.c server/waiter.h"
BAD=0
say() {
    echo "$1"
    BAD=$((BAD + 1))
}
# The code of FILE... without comments, as "file:code" lines (strings stay; enough for names like sqlite3_).
code() {
    awk '
        FNR == 1 { incomment = 0 }
        {
            out = ""; s = $0
            while (s != "") {
                if (incomment) {
                    i = index(s, "*/")
                    if (!i) { s = ""; break }
                    s = substr(s, i + 2); incomment = 0
                    continue
                }
                a = index(s, "/*"); b = index(s, "//")
                if (a && (!b || a < b)) { out = out substr(s, 1, a - 1); s = substr(s, a + 2); incomment = 1 }
                else if (b) { out = out substr(s, 1, b - 1); s = "" }
                else { out = out s; s = "" }
            }
            print FILENAME ":" out
        }' "$@"
}
in_list() { # in_list WORD LIST...
    w=$1
    shift
    for x in "$@"; do [ "$x" = "$w" ] && return 0; done
    return 1
}

SRC=$(ls include/polydep/*.h solver/*.[ch] core/*.[ch] server/*.[ch] cli/*.[ch] 2>/dev/null)
TESTSRC=$(ls tests/*.[ch] tests/*/*.[ch] 2>/dev/null)

# format (one clang-format for all files; it names each file it would change)
# shellcheck disable=SC2086
for f in $("$CLANG_FORMAT" --dry-run -Werror $SRC $TESTSRC 2>&1 | sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' | sort -u); do
    say "format: $f is not clang-format clean (make format)"
done

# layers: every file that a layer may include, then one pass over the includes
# shellcheck disable=SC2086
LAYERS=$(awk -v known="$(ls include/polydep/*.h core/*.h server/*.h cli/*.h 2>/dev/null | sed 's#^include/##' | tr '\n' ' ')" '
    BEGIN { n = split(known, k, " "); for (i = 1; i <= n; i++) have[k[i]] = 1 }
    /^[ \t]*#[ \t]*include[ \t]*"/ {
        inc = $0; sub(/^[^"]*"/, "", inc); sub(/".*/, "", inc)
        layer = FILENAME; sub(/\/.*/, "", layer)
        if (layer == "include" || layer == "solver") dirs = "include"
        else if (layer == "core") dirs = "include core"
        else dirs = "include core " layer
        if (inc ~ /\.\./) { print "layers: " FILENAME ":" FNR ": #include \"" inc "\" climbs out of the include paths"; next }
        ok = have[inc] && inc ~ /^polydep\//
        m = split(dirs, d, " ")
        for (i = 2; i <= m; i++) if (have[d[i] "/" inc]) ok = 1
        if (!ok) print "layers: " FILENAME ":" FNR ": #include \"" inc "\" is not in " dirs " (the " layer " layer may not use it)"
    }' $SRC)
[ -n "$LAYERS" ] && while IFS= read -r l; do say "$l"; done <<EOT
$LAYERS
EOT

# sqlite, mhd
# shellcheck disable=SC2086
CODE=$(code $SRC)
for f in $(echo "$CODE" | grep -a '\<sqlite3' | cut -d: -f1 | sort -u); do
    # shellcheck disable=SC2086
    in_list "$f" $STORE || say "sqlite: $f calls SQLite; only the store may ($STORE)"
done
for f in $(echo "$CODE" | grep -a 'MHD_\|microhttpd\.h' | cut -d: -f1 | sort -u); do
    case $f in server/*) ;; *) say "mhd: $f uses libmicrohttpd; only server/ may" ;; esac
done

# shellcheck disable=SC2086
for f in $(echo "$CODE" | grep -a 'MHD_\|microhttpd\.h\|#[[:space:]]*include[[:space:]]*"http\.h"' | cut -d: -f1 | sort -u); do
    in_list "$f" $POOL && say "pool: $f speaks HTTP; the pool knows a request only through its waiter (server/waiter.h)"
done

# suites
for f in tests/unit/test_*.c tests/api/test_*.c; do
    [ -f "$f" ] || continue
    stem=$(basename "$f" .c)
    stem=${stem#test_}
    case $f in tests/api/*) want=api_$stem ;; *) want=$stem ;; esac
    for s in $(grep -o 'PD_\(VERIFY_\)\{0,1\}TEST([[:space:]]*[A-Za-z0-9_]*' "$f" | sed 's/.*(//' | sort -u); do
        [ "$s" = "$want" ] || say "suites: $f registers suite '$s'; a file's suite is named after it: '$want'"
    done
done

if [ $BAD -gt 0 ]; then
    echo "check: $BAD problem(s)"
    exit 1
fi
echo "check: clean (format, layers, sqlite, mhd, pool, suites)"
