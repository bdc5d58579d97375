#!/usr/bin/env bash
# Renders one shard of a gemfire sequence per array task:
#
#   sbatch --array=0-7 farm/slurm/render.sbatch SEQUENCE.ron [render options...]
#
# Task K of N renders `--shard K/N` of the selection (every N-th frame; add --chunk C for
# runs of C consecutive frames). Frames already complete are skipped, so resubmitting the
# same command renders only what is missing. scancel sends SIGTERM: the task stops within
# seconds, removes its temporary file and exits 143. Set GEMFIRE to the binary if it is not
# on PATH.
#SBATCH --job-name=gemfire
#SBATCH --cpus-per-task=2
#SBATCH --output=gemfire-%A_%a.log
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?submit as an array job: sbatch --array=0-N ...}"
exec "${GEMFIRE:-gemfire}" render "$@" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    --threads "${SLURM_CPUS_PER_TASK:-2}"
