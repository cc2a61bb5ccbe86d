#!/bin/sh
# The OpenAPI document as the contract (make test): redocly's recommended rules with no error and no warning,
# then every response the API tests received (RECORD, written by tests/api/daemon.c under PD_TEST_RECORD)
# validated against it with ajv (conform.mjs). Prints "N passed, N failed".
# Usage: tests/contract/run.sh RECORD_JSONL
set -u
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
REC=${1:-}
fail() { echo "contract: $1"; echo "0 passed, 1 failed"; exit 1; }
command -v node >/dev/null 2>&1 || fail "node not found; 'make deps' installs nodejs and npm"
# @redocly/cli and ajv from the committed lock file; an existing node_modules is used as is (offline).
if [ ! -f "$HERE/node_modules/ajv/package.json" ] || [ ! -f "$HERE/node_modules/@redocly/cli/package.json" ]; then
    (cd "$HERE" && npm ci --no-audit --no-fund --loglevel=error >/dev/null) ||
        fail "npm ci failed and tests/contract/node_modules lacks @redocly/cli or ajv"
fi
P=0
F=0
OUT=$(cd "$HERE" && node node_modules/@redocly/cli/bin/cli.js lint --format stylish "$ROOT/schema/openapi.json" 2>&1)
if echo "$OUT" | grep -Eq '^ +[0-9]+:[0-9]+ +(error|warning) '; then
    echo "$OUT" | grep -E '^ +[0-9]+:[0-9]+ +(error|warning) '
    echo "fail contract.redocly_lint_recommended"
    F=$((F + 1))
else
    echo "ok   contract.redocly_lint_recommended (0 errors, 0 warnings)"
    P=$((P + 1))
fi
if [ -z "$REC" ] || [ ! -s "$REC" ]; then
    echo "fail contract.responses_conform: no recorded responses (run build/run_tests with PD_TEST_RECORD=FILE)"
    F=$((F + 1))
else
    LINE=$(node "$HERE/conform.mjs" "$ROOT/schema/openapi.json" "$REC" | tee /dev/stderr | tail -n 1)
    n_ok=$(echo "$LINE" | sed -nE 's/^([0-9]+) passed, ([0-9]+) failed$/\1/p')
    n_bad=$(echo "$LINE" | sed -nE 's/^([0-9]+) passed, ([0-9]+) failed$/\2/p')
    if [ -n "$n_bad" ] && [ "$n_bad" -eq 0 ] && [ "$n_ok" -gt 0 ]; then
        echo "ok   contract.responses_conform ($n_ok responses of the API tests valid against schema/openapi.json)"
        P=$((P + 1))
    else
        echo "fail contract.responses_conform (${n_bad:-?} of $((${n_ok:-0} + ${n_bad:-0})) responses do not conform)"
        F=$((F + 1))
    fi
fi
echo "$P passed, $F failed"
[ "$F" -eq 0 ]
