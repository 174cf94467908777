#!/usr/bin/env bash
# The Slurm stage of scripts/test.sh: scripts/slurm_sweep.sh against a real single-node Slurm
# cluster (tests/slurm/), started under a temporary directory and stopped by process id at the end,
# also when a check fails. Checks:
#   1. a small sweep through the one command gives the local sweep's summary.csv (timing columns
#      excepted), in ceil(6/2) = 3 tasks of 2 jobs, never two at once under --max-running 1;
#   2. a task cancelled with scancel mid-run loses only its own jobs, and the same command run
#      again submits only those and completes the sweep with every job once;
#   3. a job whose run refuses its config is reported: counted in status.json, with the run's
#      error in its log, and the command exits non-zero;
#   while the array of 2 runs, a second slurm_sweep.sh and a local sweep on its directory refuse.
#   tests/slurm/slurm_test.sh [EXE]   (needs scripts/setup.sh --with-slurm; about a minute)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
cd "$repo"
exe=$(realpath "${1:-build/dropout_mpc}")
tmp=$(mktemp -d /tmp/dmpc-slurm.XXXXXX)
# shellcheck source=cluster.sh
source tests/slurm/cluster.sh
cleanup() {
  local rc=$?
  [ -z "${SLURM_CONF:-}" ] || scancel --user="$(id -un)" 2>/dev/null || true
  cluster_stop "$tmp/cluster"
  if [ "$rc" -ne 0 ]; then
    echo "slurm_test: failed; daemon logs:" >&2
    tail -n 20 "$tmp"/cluster/log/*.log >&2 2>/dev/null || true
  fi
  rm -rf "$tmp"
  exit "$rc"
}
trap cleanup EXIT
fail() { echo "slurm_test: FAIL: $*" >&2; exit 1; }
ok() { echo "slurm_test: ok: $*"; }
start=$(date +%s)
cluster_start "$tmp/cluster"
ok "single-node cluster up in $(( $(date +%s) - start )) s ($(sinfo -h -o '%P %D %c') : partition, nodes, cpus)"

# Columns that depend on the machine's speed, not on the run.
no_timing() { python3 -c 'import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, h in enumerate(rows[0]) if not h.endswith(("_step_median_ms", "_step_p95_ms"))]
for r in rows: print(",".join(r[i] for i in keep))' "$1"; }
# Largest number of task intervals (start, end in the task logs) that overlap.
max_overlap() { python3 -c 'import glob, re, sys
ev = []
for f in glob.glob(sys.argv[1] + "/task-*.out"):
    t = open(f).read()
    s = re.search(r"start (\d+\.\d+)", t); e = re.search(r"failed, end (\d+\.\d+)", t)
    ev += [(float(s.group(1)), 1), (float(e.group(1)), -1)]
n = m = 0
for _, d in sorted(ev, key=lambda x: (x[0], x[1])):
    n += d; m = max(m, n)
print(m)' "$1"; }

# 1. The one command against a local sweep.
# shellcheck disable=SC2054  # the commas are --grid value lists
small=(--base configs/parking.json --grid ensemble.M=1,2 --seeds 0-2 --set scenario.max_time=0.5)
"$exe" sweep "${small[@]}" --jobs 2 --out "$tmp/local" > /dev/null 2>&1 || fail "local sweep"
scripts/slurm_sweep.sh --chunk 2 --max-running 1 --wait --exe "$exe" "${small[@]}" --out "$tmp/s1" > "$tmp/s1.out" 2>&1 \
  || { cat "$tmp/s1.out" >&2; fail "slurm sweep 1"; }
diff <(no_timing "$tmp/local/summary.csv") <(no_timing "$tmp/s1/summary.csv") > "$tmp/diff" \
  || { cat "$tmp/diff" >&2; fail "summary.csv differs from the local sweep's"; }
ok "6-job sweep through slurm_sweep.sh: summary.csv equals the local sweep's ($(wc -l < "$tmp/s1/summary.csv") lines, timing columns excepted)"
tasks=$(find "$tmp/s1/slurm" -name "task-*.out" | wc -l)
[ "$tasks" -eq 3 ] || fail "chunk 2: expected 3 array tasks, found $tasks task logs"
for f in "$tmp"/s1/slurm/task-*.out; do
  [ "$(grep -c '^job line .*: exit 0' "$f")" -eq 2 ] || { cat "$f" >&2; fail "$f: expected 2 jobs with exit 0"; }
done
overlap=$(max_overlap "$tmp/s1/slurm")
[ "$overlap" -eq 1 ] || fail "--max-running 1: $overlap tasks ran at once"
grep -q "ArrayTaskId=3 " "$tmp/cluster/log/jobcomp.txt" || fail "jobcomp.txt has no record of array task 3"
ok "chunking: 3 tasks of 2 jobs; concurrency limit %1: at most $overlap task at once on a $(nproc)-cpu node"

# 2. scancel one task mid-run; the rerun submits only its lost jobs.
# Converged SLSQP members: about 1.5-2 s per job on this machine, so that the cancel lands mid-job.
# shellcheck disable=SC2054  # the commas are --grid value lists
long=(--base configs/parking.json --grid ensemble.M=6,8,10 --seeds 0-1 --set mpc.solver.method=slsqp
      --set mpc.solver.slsqp.maxeval=1000 --set mpc.solver.slsqp.blocking.length=1)
id=$(scripts/slurm_sweep.sh --chunk 2 --exe "$exe" "${long[@]}" --out "$tmp/s2" 2> "$tmp/s2.err") \
  || { cat "$tmp/s2.err" >&2; fail "slurm sweep 2 submit"; }
# One writer: while the array is queued or running, a second submission and a local sweep refuse.
set +e
again=$(scripts/slurm_sweep.sh --chunk 2 --exe "$exe" "${long[@]}" --out "$tmp/s2" 2>&1); rc_again=$?
local_sweep=$("$exe" sweep "${long[@]}" --out "$tmp/s2" 2>&1); rc_local=$?
set -e
if ! { [ "$rc_again" -eq 2 ] && grep -q "another writer holds it: Slurm array job $id is still pending or running" <<<"$again"; }; then
  fail "a second slurm_sweep.sh while array $id runs: exit $rc_again: $again"
fi
if ! { [ "$rc_local" -eq 2 ] && grep -q "Slurm array job $id" <<<"$local_sweep"; }; then
  fail "a local sweep while array $id runs: exit $rc_local: $local_sweep"
fi
[ "$(find "$tmp/s2/slurm" -name "jobs-*.txt" | wc -l)" -eq 1 ] || fail "the refused submission wrote a job list"
ok "while array $id runs, a second slurm_sweep.sh and a local sweep on its directory refuse (exit 2, naming the array)"
first_log=$(head -n 1 "$tmp"/s2/slurm/jobs-*.txt | sed "s/.*> '\(.*\)' 2>&1$/\1/")
for (( i = 0; i < 300; i++ )); do [ -s "$first_log" ] || [ -f "$first_log" ] && break; sleep 0.1; done
[ -f "$first_log" ] || fail "task 1 did not start its first job within 30 s"
scancel "${id}_1"
for (( i = 0; i < 600; i++ )); do [ -z "$(squeue -h -j "$id" 2>/dev/null)" ] && break; sleep 0.1; done
[ -z "$(squeue -h -j "$id")" ] || fail "array $id still queued 60 s after the scancel"
set +e
"$exe" summarize "$tmp/s2" > "$tmp/s2.sum" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] || fail "summarize of a sweep with a cancelled task exited 0"
read -r done_n lost_n < <(python3 -c 'import json, sys
s = json.load(open(sys.argv[1]))
print(s["done"], s["total"] - s["done"])' "$tmp/s2/status.json")
# Lines 1-2 belong to the cancelled task 1; lines 3-6 to tasks 2 and 3.
python3 -c 'import json, sys
states = [j["state"] for j in json.load(open(sys.argv[1] + "/status.json"))["jobs"]]
assert all(x == "done" for x in states[2:]) and any(x != "done" for x in states[:2]), states' "$tmp/s2" ||
  fail "scancel: jobs of other tasks were lost, or a cancelled job looks complete"
lost=$(python3 -c 'import json, sys
print("; ".join(j["job"] + ": " + j["state"] for j in json.load(open(sys.argv[1]))["jobs"] if j["state"] != "done"))' "$tmp/s2/status.json")
stamps=$(find "$tmp/s2" -name summary.json -path '*seed=*' -exec stat -c '%n %Y.%y' {} + | sort)
ok "scancel of task 1 mid-run: $done_n jobs done, $lost_n lost, all of them task 1's ($lost)"
scripts/slurm_sweep.sh --chunk 2 --wait --exe "$exe" "${long[@]}" --out "$tmp/s2" > "$tmp/s2b.out" 2>&1 \
  || { cat "$tmp/s2b.out" >&2; fail "rerun after scancel"; }
grep -q "slurm_sweep.sh: $lost_n jobs of" "$tmp/s2b.out" || { cat "$tmp/s2b.out" >&2; fail "the rerun did not submit exactly the $lost_n lost jobs"; }
[ "$(tail -n +2 "$tmp/s2/summary.csv" | cut -d, -f1,2 | sort -u | wc -l)" -eq 6 ] || fail "after the rerun, summary.csv does not hold the 6 jobs once each"
[ "$(tail -n +2 "$tmp/s2/summary.csv" | wc -l)" -eq 6 ] || fail "after the rerun, summary.csv has duplicate rows"
while read -r f rest; do
  [ "$(stat -c '%Y.%y' "$f")" = "$rest" ] || fail "$f: a job done before the scancel was run again"
done <<<"$stamps"
ok "the rerun submitted only the $lost_n lost jobs; the sweep is complete with every job once"

# 3. A job that its run refuses.
# The sweep checks each job's config, not the weights file it names: the run refuses this one.
echo '{"layers": [' > "$tmp/model.json"
bad=(--base configs/parking.json --grid "model.weights=data/jackal_mlp.json,$tmp/model.json" --seeds 0 --set scenario.max_time=0.5)
set +e
scripts/slurm_sweep.sh --chunk 2 --wait --exe "$exe" "${bad[@]}" --out "$tmp/s3" > "$tmp/s3.out" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] || { cat "$tmp/s3.out" >&2; fail "a failed job: slurm_sweep.sh --wait exited 0"; }
grep -q "1 done, 1 failed" "$tmp/s3.out" || { cat "$tmp/s3.out" >&2; fail "the failed job is not counted"; }
grep -q "failed: parking/model.weights=.*model.json_seed=0: 2: .*model.json" "$tmp/s3.out" \
  || { cat "$tmp/s3.out" >&2; fail "the failure line does not name the run and its error"; }
grep -q "exit 2" "$tmp"/s3/slurm/task-*.out || fail "the task log does not show the job's exit status"
ok "a refused job is reported: $(grep 'failed: parking' "$tmp/s3.out" | head -n 1)"
echo "slurm_test: all checks passed in $(( $(date +%s) - start )) s"
