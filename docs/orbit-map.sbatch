#!/bin/bash
# A Slurm job array for `paper-repro orbit-map`: each array task computes one
# shard (every N-th value), then `merge` joins them (run it once all tasks are
# done, e.g. as a dependent job: sbatch --dependency=afterok:<jobid> ...).
#
#   sbatch --array=1-8 docs/orbit-map.sbatch
#   paper-repro merge --out fold-map fold-map-shards/*
#
# The merged map.csv is byte-identical to the one an unsharded run writes.
#SBATCH --job-name=orbit-map
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=orbit-map-%A_%a.log
set -euo pipefail
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
K=${SLURM_ARRAY_TASK_ID:?run as a job array}
# Fold and Hopf velocity of phase I over F0 = 1000..2000 N (21 values).
RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1} \
  paper-repro orbit-map --param v0 --from 1e-4 --to 4e-3 --over f0 --values 1000:2000:21 \
    --shard "$K/$N" --out "fold-map-shards/$K"
