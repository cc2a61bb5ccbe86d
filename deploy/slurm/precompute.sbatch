#!/bin/bash
# precompute.sbatch — one eta map as a Slurm job array: task i (SLURM_ARRAY_TASK_ID) computes every Nth
# grid point (polydep map --shard i/N) into a SQLite file on the node's local disk, then moves the finished
# file into the shared directory under a temporary name and renames it (a half-written shard is never
# merged). A requeued task resumes: points already in its file are skipped.
#
#   sbatch deploy/slurm/precompute.sbatch            (or deploy/slurm/submit.sh, which chains the merge)
#
# N is the array size: keep --array=0-(N-1) and SHARDS in step. %8 caps the tasks running at once.
#SBATCH --job-name=polydep-map
#SBATCH --array=0-31%8
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=12:00:00
#SBATCH --requeue
#SBATCH --output=polydep-map-%A_%a.out
set -euo pipefail

SHARDS=32
POLYDEP=${POLYDEP:-polydep}                    # the polydep binary (module load, or a path)
SHARED_DIR=${SHARED_DIR:-$PWD/shards}          # on the cluster file system
LOCAL_DIR=${SLURM_TMPDIR:-${TMPDIR:-/tmp}}     # node-local: SQLite's WAL wants a local disk
GRID=${GRID:-"v=200,300,400;d=10:50:5;rho=2.95:10.95:1"}   # the seed paper's Fig. 5 map
MESH=${MESH:-standard}                         # the mesh level the daemons run (polydepd --mesh)
THREADS=${SLURM_CPUS_PER_TASK:-1}              # polydep map solves this many points at a time
i=${SLURM_ARRAY_TASK_ID:?run me with sbatch --array}

mkdir -p "$SHARED_DIR"
out="$LOCAL_DIR/polydep-shard-$i.db"
# Resume a requeued task from its last published file.
[ -f "$SHARED_DIR/shard-$i.db" ] && cp "$SHARED_DIR/shard-$i.db" "$out"
"$POLYDEP" map --substrate pa6 --grid "$GRID" --mesh "$MESH" --shard "$i/$SHARDS" --threads "$THREADS" --out "$out"
cp "$out" "$SHARED_DIR/shard-$i.db.part"
mv "$SHARED_DIR/shard-$i.db.part" "$SHARED_DIR/shard-$i.db"
rm -f "$out"
