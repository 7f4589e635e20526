#!/bin/bash
# The merge of a partitioned planet-tile build (docs/cluster.md), once every
# task of the planet-build.sbatch array has succeeded:
#
#   sbatch --dependency=afterok:BUILD_JOB --kill-on-invalid-dep=yes planet-merge.sbatch OUTPUT [merge options]
#
# It checks that every partition is done, builds the levels above them and
# moves the finished pyramid to OUTPUT (add --force where the build had it).
# PLANET_TILE names the program (default: planet-tile on the PATH).
#SBATCH --job-name=planet-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: sbatch --dependency=afterok:JOB $0 OUTPUT [planet-tile merge options]" >&2
  exit 2
fi
output=$1
shift
exec "${PLANET_TILE:-planet-tile}" merge -o "$output" -j "${SLURM_CPUS_PER_TASK:-1}" "$@"
