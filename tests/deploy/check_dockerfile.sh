#!/bin/sh
# check_dockerfile.sh — deploy/Dockerfile cannot be built here (no container engine), so check it against
# this machine's Debian 12 instead: the build stage installs every -dev package tests/deps.sh needs, and
# the slim runtime stage's packages (with their dependencies) provide every shared library the built
# polydepd and polydep load. Prints what is wrong, exits 1 then. Usage: check_dockerfile.sh ROOT BUILD_DIR
set -u
root=$1
bin=$2
docker="$root/deploy/Dockerfile"
status=0
stage() { # the words of the apt-get install list in the stage starting at FROM $1
    awk -v from="$1" '$1 == "FROM" { on = ($2 == from) } on' "$docker" |
        sed -n '/--no-install-recommends/,/&&/p' | tr -s ' \\' '\n' | grep -E '^[a-z0-9][a-z0-9.+-]+$' |
        grep -v -E '^(apt-get|install|rm|useradd|DEBIAN_FRONTEND.*)$'
}
build_pkgs=$(stage debian:12)
run_pkgs=$(stage debian:12-slim)
[ -n "$build_pkgs" ] || { echo "no build stage FROM debian:12 with an apt-get install list"; exit 1; }
[ -n "$run_pkgs" ] || { echo "no runtime stage FROM debian:12-slim with an apt-get install list"; exit 1; }

# The first PKGS="..." list of tests/deps.sh only: test-only tools are appended on later lines.
first_list=$(awk '/^PKGS="/ { on = 1 } on { print; q += gsub(/"/, "\""); if (q >= 2) exit }' "$root/tests/deps.sh")
for p in $(echo "$first_list" | tr -s ' "=' '\n' | grep -- '-dev$'); do
    echo "$build_pkgs" | grep -qx "$p" || { echo "build stage lacks $p (tests/deps.sh has it)"; status=1; }
done

closure=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks \
    --no-replaces --no-enhances $run_pkgs 2>/dev/null | grep -v '^ ' | sed 's/:.*//' | sort -u)
# The libraries the binaries load (not the sanitizer runtimes of a test build), owners found in one call.
libs=$(ldd "$bin/polydepd" "$bin/polydep" | awk '/=>/ { print $3 }' | sort -u)
if echo "$libs" | grep -q -E '/lib(asan|ubsan|tsan)\.'; then
    echo "ok: sanitizer build; the library check runs on the normal build"
    exit $status
fi
# dpkg knows /usr/lib/... and /lib/... by the multiarch directory and the file name.
owners=$(dpkg -S $(for l in $libs; do d=${l%/*}; echo "*/${d##*/}/${l##*/}"; done) 2>/dev/null)
for lib in $libs; do
    d=${lib%/*}
    pkg=$(echo "$owners" | grep -F "/${d##*/}/${lib##*/}" | head -n 1 | cut -d: -f1)
    [ -n "$pkg" ] || { echo "no Debian package owns $lib"; status=1; continue; }
    echo "$closure" | grep -qx "$pkg" || { echo "runtime stage does not bring $pkg ($lib)"; status=1; }
done
[ $status -eq 0 ] && echo "ok: build stage $(echo $build_pkgs | wc -w) packages, runtime $(echo $run_pkgs | wc -w) packages cover the $(echo $libs | wc -w) libraries the binaries load"
exit $status
