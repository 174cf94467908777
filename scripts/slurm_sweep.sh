#!/usr/bin/env bash
# Runs a sweep on Slurm in one command: emits the jobs that are not done, submits them as one array
# of chunked tasks (scripts/slurm_array.sh), and either waits and gathers the results (summarize)
# or returns at once with the array's job id.
#
#   scripts/slurm_sweep.sh [OPTIONS] SWEEP_ARGS... [-- SBATCH_OPTIONS...]
#     --chunk K         sweep jobs per array task (default 20): T = ceil(pending / K) array tasks
#     --max-running P   at most P array tasks at once (sbatch --array=1-T%P; default: no limit)
#     --wait            wait for the array, then run `dropout_mpc summarize` (exit 1 unless every job is done)
#     --exe PATH        the dropout_mpc executable (default: build/dropout_mpc of this repository)
#   SWEEP_ARGS are those of `dropout_mpc sweep` (--config or --base/--grid/--seeds/--set/--out);
#   everything after `--` goes to sbatch (for example --partition=short --time=00:30:00 --account=lab).
#
# Running the same command again submits only the jobs that are missing (a job is done when its
# run directory is complete). One writer at a time: while this script runs, or the array it
# submitted is pending or running, another slurm_sweep.sh, sweep or summarize on the same
# directory refuses with exit 2 and names the holder. Each task's log is SWEEP_DIR/slurm/task-<array>_<task>.out; each job's
# log is SWEEP_DIR/logs/<scenario>__<job>.log. The repository and SWEEP_DIR must be on a
# filesystem that the compute nodes share. See docs/slurm.md.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
chunk=20
max_running=""
wait_for=0
exe="$repo/build/dropout_mpc"
sweep_args=()
sbatch_args=()
die() { echo "slurm_sweep.sh: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --chunk) [ $# -ge 2 ] || die "--chunk needs a value"; chunk=$2; shift 2 ;;
    --max-running) [ $# -ge 2 ] || die "--max-running needs a value"; max_running=$2; shift 2 ;;
    --wait) wait_for=1; shift ;;
    --exe) [ $# -ge 2 ] || die "--exe needs a value"; exe=$2; shift 2 ;;
    --emit-jobs|--jobs) die "$1: not an option here (slurm_sweep.sh emits the jobs; Slurm runs them)" ;;
    --) shift; sbatch_args=("$@"); break ;;
    *) sweep_args+=("$1"); shift ;;
  esac
done
[[ "$chunk" =~ ^[1-9][0-9]*$ ]] || die "--chunk: expected a positive integer, got '$chunk'"
[ -z "$max_running" ] || [[ "$max_running" =~ ^[1-9][0-9]*$ ]] || die "--max-running: expected a positive integer, got '$max_running'"
[ -x "$exe" ] || die "$exe: not an executable (build first: scripts/build.sh, or give --exe)"
command -v sbatch >/dev/null || die "sbatch: not found (is this a Slurm login node? scripts/setup.sh --with-slurm installs the client)"

# 1. The sweep directory (checked, nothing written), and its lock (sweep_lock.hpp): this script
# holds SWEEP_DIR/.lock from here to its end; the dropout_mpc commands it starts inherit it. The
# array it submits holds the directory after that, through SWEEP_DIR/slurm/array.
out=$("$exe" sweep "${sweep_args[@]}" --dry-run 2>/dev/null) || { "$exe" sweep "${sweep_args[@]}" --dry-run >/dev/null; exit 2; }
mkdir -p "$out/slurm"
lock="$out/.lock"
exec 9<>"$lock"
flock -n 9 || die "$out: another writer holds it: $(cat "$lock") (or the jobs it started); wait for it to end"
echo "slurm_sweep.sh, pid $$ on host $(hostname) since $(date -u +%Y-%m-%dT%H:%M:%SZ)" > "$lock"
export DROPOUT_MPC_SWEEP_LOCK_FD=9
tmp=$(mktemp)
trap 'rm -f "$tmp"; : > "$lock"' EXIT
# The jobs that are not done (this also refuses while an earlier array is pending or running).
emit=$("$exe" sweep "${sweep_args[@]}" --emit-jobs "$tmp" 2>&1) || { echo "$emit" >&2; exit 2; }
n=$(wc -l < "$tmp")
if [ "$n" -eq 0 ]; then
  echo "slurm_sweep.sh: every job of $out is done; nothing to submit" >&2
  [ "$wait_for" -eq 0 ] || "$exe" summarize "$out"
  exit 0
fi
jobs_file="$(cd "$out/slurm" && pwd)/jobs-$(date +%Y%m%dT%H%M%S)-$$.txt"
mv "$tmp" "$jobs_file"

# 2. One array: ceil(n / chunk) tasks, at most P at once.
tasks=$(( (n + chunk - 1) / chunk ))
array="1-$tasks${max_running:+%$max_running}"
submit=(sbatch --parsable --array="$array" --output="$(cd "$out/slurm" && pwd)/task-%A_%a.out" "${sbatch_args[@]}")
echo "slurm_sweep.sh: $n jobs of $out in $tasks array tasks of up to $chunk (--array=$array); jobs in $jobs_file" >&2
id=$("${submit[@]}" "$repo/scripts/slurm_array.sh" "$jobs_file" "$chunk")
id=${id%%;*}
echo "$id" > "$out/slurm/array"  # the array holds the directory until it ends, whatever becomes of this script
if [ "$wait_for" -eq 0 ]; then
  echo "slurm_sweep.sh: submitted array job $id; when it is done: $exe summarize $out" >&2
  echo "$id"
  exit 0
fi
# 3. --wait: a one-line job that depends on the whole array returns when every task has ended.
set +e
sbatch --wait --quiet --dependency="afterany:$id" --output=/dev/null "${sbatch_args[@]}" --wrap=true
rc=$?
set -e
echo "slurm_sweep.sh: array job $id ended (the waiting job's sbatch exit $rc)" >&2
"$exe" summarize "$out"
