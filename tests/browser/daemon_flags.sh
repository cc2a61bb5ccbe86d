#!/bin/sh
# The polydepd flags the browser test starts the daemon with: the coarsest mesh when the daemon offers one,
# so a solve behind the page takes seconds. Usage: daemon_flags.sh PATH_TO_POLYDEPD
help=$("$1" --help 2>&1)
flags=""
case "$help" in *--workers*) flags="$flags --workers 2" ;; esac
echo "$flags"
