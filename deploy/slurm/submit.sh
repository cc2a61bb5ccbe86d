#!/bin/sh
# submit.sh — submit the map array and a merge job that starts only when every array task succeeded.
#   SHARED_DIR=/scratch/$USER/polydep GRID='v=200:1000:25;d=10:50:5;p=Cu' sh deploy/slurm/submit.sh
set -eu
here=$(dirname "$0")
array=$(sbatch --parsable --export=ALL "$here/precompute.sbatch")
merge=$(sbatch --parsable --export=ALL --dependency=afterok:"${array%%;*}" "$here/merge.sbatch")
echo "map array: $array   merge: $merge (runs after the array succeeded)"
