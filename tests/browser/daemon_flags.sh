#!/bin/sh
# The polydepd flags the browser test starts the daemon with, among those this build offers: the coarse
# mesh (a solve in about a second), no background precompute of the paper's map (the test seeds the few
# map points it checks), two solver threads. PD_BROWSER_MESH=standard uses the mesh of `make run` (for the
# README's screenshot). Usage: daemon_flags.sh PATH_TO_POLYDEPD
help=$("$1" --help 2>&1)
flags=""
case "$help" in *--mesh*) flags="$flags --mesh ${PD_BROWSER_MESH:-coarse}" ;; esac
case "$help" in *--no-precompute*) flags="$flags --no-precompute" ;; esac
case "$help" in *--workers*) flags="$flags --workers 2" ;; esac
echo "$flags"
