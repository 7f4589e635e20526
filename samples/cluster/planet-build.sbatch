#!/bin/bash
# One partition of a partitioned planet-tile build, as one task of a Slurm
# job array (docs/cluster.md). Submit N tasks, then the merge:
#
#   build=$(sbatch --parsable --array=1-N planet-build.sbatch INPUT OUTPUT [build options])
#   sbatch --dependency=afterok:$build --kill-on-invalid-dep=yes planet-merge.sbatch OUTPUT
#
# Task I runs `planet-tile build INPUT -o OUTPUT --partition I/N` with as
# many threads as the task has CPUs. N is the array's largest index; when
# resubmitting only some tasks (--array=3,7), say N with PLANET_PARTITIONS=N
# (sbatch --export=ALL,PLANET_PARTITIONS=N). A task that died is simply run
# again: the partition resumes, and a finished one does nothing. INPUT and
# OUTPUT must be on a file system every node sees. PLANET_TILE names the
# program (default: planet-tile on the PATH).
#SBATCH --job-name=planet-build
#SBATCH --cpus-per-task=1
#SBATCH --requeue
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=1-N $0 INPUT OUTPUT [planet-tile build options]" >&2
  exit 2
fi
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "$0: run it as a job array: sbatch --array=1-N $0 INPUT OUTPUT ..." >&2
  exit 2
fi
input=$1
output=$2
shift 2
count=${PLANET_PARTITIONS:-$SLURM_ARRAY_TASK_MAX}
exec "${PLANET_TILE:-planet-tile}" build "$input" -o "$output" \
  --partition "$SLURM_ARRAY_TASK_ID/$count" -j "${SLURM_CPUS_PER_TASK:-1}" "$@"
