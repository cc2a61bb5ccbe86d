#!/bin/bash
# merge.sbatch — after every precompute task succeeded: merge the shards into one map database
# (idempotent; shards from another solver or material version are refused) and publish it as
# $SHARED_DIR/polydep.db for the daemons (copy it to each daemon's local disk before serving).
#SBATCH --job-name=polydep-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=polydep-merge-%j.out
set -euo pipefail

POLYDEP=${POLYDEP:-polydep}
SHARED_DIR=${SHARED_DIR:-$PWD/shards}
LOCAL_DIR=${SLURM_TMPDIR:-${TMPDIR:-/tmp}}
db="$LOCAL_DIR/polydep-merge.db"
[ -f "$SHARED_DIR/polydep.db" ] && cp "$SHARED_DIR/polydep.db" "$db"
"$POLYDEP" merge "$SHARED_DIR"/shard-*.db --into "$db"
cp "$db" "$SHARED_DIR/polydep.db.part"
mv "$SHARED_DIR/polydep.db.part" "$SHARED_DIR/polydep.db"
rm -f "$db"
