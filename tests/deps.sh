#!/bin/sh
# Install, with apt-get and only when missing, what the build and the tests need (Debian 12, as root).
# Quiet and idempotent when everything is already there. Add a package here, not in the Makefile.
set -eu
PKGS="gcc make pkg-config git libmicrohttpd-dev libcjson-dev libsqlite3-dev sqlite3 libgsl-dev
      libcurl4-openssl-dev curl nginx systemd python3-yaml chromium nodejs npm"
missing=""
# Test-only tools, kept off the first list (the Dockerfile's build stage mirrors that one): libFuzzer and the
# sanitizer runtimes for the fuzz targets, valgrind for make verify.
PKGS="$PKGS clang-14 libclang-rt-14-dev valgrind"
# Firefox for the web page's second browser run (tests/browser/firefox.mjs).
PKGS="$PKGS firefox-esr"
# promtool (Debian's prometheus package) checks the /metrics text (api_contract.metrics_*).
PKGS="$PKGS prometheus"
for p in $PKGS; do
    # node and npm may come from outside Debian's archive (for example a nodesource nodejs that bundles
    # npm, where installing Debian's npm would conflict): a working command counts as installed.
    case "$p" in nodejs) command -v node >/dev/null 2>&1 && continue ;; npm) command -v npm >/dev/null 2>&1 && continue ;; esac
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    echo "deps: installing$missing"
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    # shellcheck disable=SC2086
    $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
# The browser test's npm package (playwright-core, no browser download), from its committed lock file.
if [ -f tests/browser/package-lock.json ] && { [ ! -f tests/browser/node_modules/playwright-core/package.json ] ||
    [ ! -f tests/browser/node_modules/axe-core/axe.min.js ]; }; then
    echo "deps: npm ci in tests/browser"
    (cd tests/browser && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
# The contract test's npm packages (@redocly/cli, ajv), from their committed lock file.
if [ -f tests/contract/package-lock.json ] && [ ! -f tests/contract/node_modules/ajv/package.json ]; then
    echo "deps: npm ci in tests/contract"
    (cd tests/contract && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
