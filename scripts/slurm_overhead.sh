#!/usr/bin/env bash
# Issue 26: what Slurm costs. One sweep of N jobs (parking, seeds 0..N-1, default config; N = 40
# unless set) run locally (`sweep --jobs 2`) and through scripts/slurm_sweep.sh --wait on the
# single-node cluster of tests/slurm/ (2 CPUs, so 2 array tasks at once) at several chunk sizes.
# Wall times are of the whole command. The node runs 2 array tasks at once, so the tasks run in
# ceil(tasks / 2) waves; the overhead per wave is (Slurm wall time - local wall time) / waves.
#   results/slurm/report.md  (committed; states its date, commit and run time)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool --with-slurm
exe=$(realpath "$exe")
n=${N:-40}
out=${OUT:-results/slurm}  # OUT=DIR: a quick look (with a small N) that keeps the committed report
mkdir -p "$out"
tmp=$(mktemp -d /tmp/dmpc-slurm-overhead.XXXXXX)
# shellcheck source=../tests/slurm/cluster.sh
source tests/slurm/cluster.sh
trap 'cluster_stop "$tmp/cluster"; rm -rf "$tmp"' EXIT
start=$(date +%s)
cluster_start "$tmp/cluster"
sweep=(--base configs/parking.json --seeds "0-$((n - 1))")
now() { date +%s%N; }
t0=$(now); "$exe" sweep "${sweep[@]}" --jobs 2 --out "$tmp/local" > /dev/null 2>&1; t1=$(now)
echo "local $(( (t1 - t0) / 1000000 ))" > "$tmp/times"  # ms
for k in 1 5 20; do
  t0=$(now)
  scripts/slurm_sweep.sh --chunk "$k" --wait --exe "$exe" "${sweep[@]}" --out "$tmp/slurm_$k" > /dev/null 2>&1
  t1=$(now)
  echo "slurm_$k $(( (t1 - t0) / 1000000 )) $(( (n + k - 1) / k ))" >> "$tmp/times"
done
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/tool.py slurm_overhead "$tmp" "$n" "$elapsed" "$stamp_commit" | tee "$out/report.md"
