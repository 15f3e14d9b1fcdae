#!/usr/bin/env bash
# Bake a trajectory library on a Slurm cluster: one array task per shard, then one merge job.
#
# Usage (from the repository root, on the login node):
#
#   scripts/slurm-bake.sh [SPEC] [OUT] [SHARDS]
#
#   SPEC    bake spec             (default configs/library.toml)
#   OUT     library to write      (default trajectories/planar3.lib)
#   SHARDS  number of array tasks (default 8)
#
# What it does:
#   1. builds `ocp-bake` once (release) so that the tasks do not race on `cargo build`;
#   2. submits a job array (`sbatch --array=0..SHARDS-1`); task I runs
#        ocp-bake --config SPEC --out OUT.shards/shard-III.lib --shard I/SHARDS --jobs $SLURM_CPUS_PER_TASK
#      (`--shard I/N` is a contiguous, deterministic slice of the spec's entries; a failed entry
#      is stored with its reason and does not fail the task);
#   3. submits a merge job with `--dependency=afterany:<array>` that runs
#        ocp-bake merge OUT.shards/shard-*.lib -o OUT --config SPEC
#      which refuses shards of another robot or duplicate entries, puts the entries back in spec
#      order (so OUT is byte-identical to a single-machine bake of SPEC) and fails, writing
#      nothing, when a shard file is missing (a task that crashed or hit its time limit).
#      `afterany`, not `afterok`: a task whose entries all failed exits 3 but still wrote its
#      shard (failures are stored with their reasons), and the merge must not wait forever on it.
#
# Re-running after a partial failure: the tasks use --resume, so a resubmitted array re-solves
# only what its shard file lacks. Logs go to OUT.shards/slurm-%A_%a.out.
#
# Resources: BAKE_CPUS cores per task (default 4, passed on as --jobs), SBATCH_TIMELIMIT per
# task (default 01:00:00); sbatch's own input variables (SBATCH_PARTITION, SBATCH_ACCOUNT, ...)
# apply as usual.
#
# Nothing here schedules work itself: Slurm does all the scheduling.
set -euo pipefail
cd "$(dirname "$0")/.."

SPEC=${1:-configs/library.toml}
OUT=${2:-trajectories/planar3.lib}
SHARDS=${3:-8}
CPUS=${BAKE_CPUS:-4}
DIR="$OUT.shards"

if ! [[ "$SHARDS" =~ ^[1-9][0-9]*$ ]]; then
  echo "slurm-bake.sh: SHARDS must be a positive integer, got '$SHARDS'" >&2
  exit 2
fi
[[ -f "$SPEC" ]] || { echo "slurm-bake.sh: spec $SPEC not found" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "slurm-bake.sh: sbatch not found; run this on a Slurm login node" >&2; exit 2; }

cargo build --release --locked --bin ocp-bake
BIN="$PWD/target/release/ocp-bake"
mkdir -p "$DIR"

ARRAY_ID=$(sbatch --parsable \
  --job-name=ocp-bake \
  --array="0-$((SHARDS - 1))" \
  --cpus-per-task="$CPUS" \
  --time="${SBATCH_TIMELIMIT:-01:00:00}" \
  --output="$DIR/slurm-%A_%a.out" \
  --wrap="I=\$SLURM_ARRAY_TASK_ID; \"$BIN\" --config \"$SPEC\" --out \"$DIR/shard-\$(printf %03d \$I).lib\" --shard \$I/$SHARDS --jobs \${SLURM_CPUS_PER_TASK:-1} --resume")
echo "submitted shard array $ARRAY_ID ($SHARDS tasks)"

MERGE_ID=$(sbatch --parsable \
  --job-name=ocp-bake-merge \
  --dependency="afterany:$ARRAY_ID" \
  --cpus-per-task=1 \
  --time=00:10:00 \
  --output="$DIR/slurm-merge-%j.out" \
  --wrap="\"$BIN\" merge \"$DIR\"/shard-*.lib -o \"$OUT\" --config \"$SPEC\" && \"$BIN\" info \"$OUT\"")
echo "submitted merge job $MERGE_ID (runs once every shard task has ended): writes $OUT"
