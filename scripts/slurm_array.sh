#!/usr/bin/env bash
# Slurm array template for an emitted sweep job list: one array task per line of jobs.txt.
#
#   ./build/dropout_mpc sweep --config configs/sweep_M_lambda.json --emit-jobs jobs.txt
#   sbatch --array=1-$(wc -l < jobs.txt) scripts/slurm_array.sh jobs.txt
#   ./build/dropout_mpc summarize results/sweep_M_lambda      # once the array is done
#
# Each line is self-contained (it cd's to the working directory and names the executable by its
# absolute path), so the repository and the sweep directory must be on a filesystem the nodes share.
#SBATCH --job-name=dropout_mpc
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
jobs_file="${1:?usage: sbatch --array=1-N scripts/slurm_array.sh jobs.txt}"
line=$(sed -n "${SLURM_ARRAY_TASK_ID}p" "$jobs_file")
[ -n "$line" ] || { echo "no job at line ${SLURM_ARRAY_TASK_ID} of $jobs_file" >&2; exit 2; }
exec bash -c "$line"
