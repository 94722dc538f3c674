#!/bin/bash
# longmotion batch as a Slurm job array: array task I of N synthesizes the lines I, I+N, I+2N, ...
# (0-based) of a job list into one output folder on the cluster's shared file system.
#
#   sbatch --array=0-15 scripts/slurm/longmotion-array.sbatch JOBS.jsonl OUT_DIR 16
#   sbatch --array=3 scripts/slurm/longmotion-array.sbatch JOBS.jsonl OUT_DIR 16   # rerun task 3: skips what it finished
#   longmotion batch-merge OUT_DIR --jobs JOBS.jsonl                                # when all tasks are done
#
# N (third argument) defaults to the array's task count; give it whenever the submitted array is
# not the whole 0..N-1 (a rerun of some tasks). LONGMOTION names the binary (default: longmotion on
# PATH); LM_BATCH_ARGS adds options (e.g. "--outputs glb,json --scene-cache 8"). Every task loads
# the weights once and prepares each scene it meets once; --threads is the task's CPU count.
#SBATCH --job-name=longmotion
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=longmotion-%A_%a.out
set -euo pipefail
JOBS=${1:?usage: sbatch --array=0-(N-1) longmotion-array.sbatch JOBS.jsonl OUT_DIR [N]}
OUT=${2:?usage: sbatch --array=0-(N-1) longmotion-array.sbatch JOBS.jsonl OUT_DIR [N]}
SHARDS=${3:-${SLURM_ARRAY_TASK_COUNT:?not an array job: submit with sbatch --array=0-(N-1)}}
# shellcheck disable=SC2086  # LM_BATCH_ARGS is a list of options
exec "${LONGMOTION:-longmotion}" batch "$JOBS" --out "$OUT" --shards "$SHARDS" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" ${LM_BATCH_ARGS:-}
