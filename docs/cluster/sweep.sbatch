#!/usr/bin/env bash
# A Slurm job array that runs one sweep in N parts, one part per array task, and a dependent job
# that merges them. Submit from the checkout's root:
#
#   sbatch --array=0-15 docs/cluster/sweep.sbatch sweeps/monte-carlo.toml out/mc
#   # when the array is done:
#   sbatch --dependency=afterok:<array job id> --wrap \
#       "prnn-cosim sweep-merge out/mc/part-* --out out/mc/merged"
#
# Each task reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT itself:
# `prnn-cosim sweep` without --shard runs part ID - MIN of COUNT (see docs/cluster/README.md). The results land
# on the shared file system under OUT/part-<task>; sweep-merge joins them and fails if a task's
# part is missing or ran twice.
#
# Requirements on the nodes: `prnn-cosim` on PATH (cargo install --path tools/cosim) and the
# packaged FMU (cargo xtask fmu) at target/fmu/PrnnAbc.fmu or given with FMU=. Each task runs
# --cpus-per-task threads: 8 below, or sbatch --cpus-per-task=N on the command line.
#SBATCH --job-name=prnn-sweep
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
#SBATCH --output=prnn-sweep-%A_%a.log
set -euo pipefail
SWEEP=${1:?usage: sbatch --array=0-N docs/cluster/sweep.sbatch SWEEP.toml OUT}
OUT=${2:?usage: sbatch --array=0-N docs/cluster/sweep.sbatch SWEEP.toml OUT}
FMU=${FMU:-target/fmu/PrnnAbc.fmu}
prnn-cosim sweep "$SWEEP" --out "$OUT/part-$SLURM_ARRAY_TASK_ID" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --fmu "$FMU"
