#!/bin/sh
# Install, with apt-get and only when missing, what the build and the tests need (Debian 12, as root).
# Quiet and idempotent when everything is already there. Add a package here, not in the Makefile.
set -eu
PKGS="gcc make pkg-config git libmicrohttpd-dev libcjson-dev libsqlite3-dev sqlite3 libgsl-dev
      libcurl4-openssl-dev curl nginx systemd python3-yaml"
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "deps: installing$missing"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
