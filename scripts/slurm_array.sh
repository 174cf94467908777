#!/usr/bin/env bash
# One Slurm array task of scripts/slurm_sweep.sh: runs CHUNK consecutive lines of an emitted job
# list (task i runs lines (i-1)*CHUNK+1 .. i*CHUNK), one after another, and goes on past a job
# that fails. Each line is self-contained: it cd's to the working directory, names the executable by
# its absolute path and writes its own log (SWEEP_DIR/logs/<scenario>__<job>.log, ending with
# "exit: N"), so the repository and the sweep directory must be on a filesystem the nodes share.
# This task's own output (Slurm's --output) lists the jobs it ran with their exit status and times.
#
#   sbatch --array=1-T[%P] scripts/slurm_array.sh JOBS_FILE CHUNK      (slurm_sweep.sh does this)
#SBATCH --job-name=dropout_mpc
#SBATCH --cpus-per-task=1
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -uo pipefail
jobs_file="${1:?usage: sbatch --array=1-T scripts/slurm_array.sh JOBS_FILE CHUNK}"
chunk="${2:?usage: sbatch --array=1-T scripts/slurm_array.sh JOBS_FILE CHUNK}"
task="${SLURM_ARRAY_TASK_ID:?not a Slurm array task}"
first=$(( (task - 1) * chunk + 1 ))
last=$(( task * chunk ))
total=$(wc -l < "$jobs_file")
[ "$first" -le "$total" ] || { echo "slurm_array: task $task: no line $first in $jobs_file ($total lines)" >&2; exit 2; }
[ "$last" -le "$total" ] || last=$total
echo "task ${SLURM_ARRAY_JOB_ID:-?}_$task on $(hostname): lines $first-$last of $jobs_file, start $(date +%s.%N)"
failed=0
for (( n = first; n <= last; n++ )); do
  line=$(sed -n "${n}p" "$jobs_file")
  t0=$(date +%s.%N)
  bash -c "$line"
  rc=$?
  echo "job line $n: exit $rc, start $t0, end $(date +%s.%N): ${line##*> }"
  [ "$rc" -eq 0 ] || failed=$((failed + 1))
done
echo "task ${SLURM_ARRAY_JOB_ID:-?}_$task: $((last - first + 1 - failed)) done, $failed failed, end $(date +%s.%N)"
[ "$failed" -eq 0 ]
