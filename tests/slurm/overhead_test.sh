#!/usr/bin/env bash
# Stage 2 of scripts/test.sh, after slurm_test.sh: scripts/slurm_overhead.sh on 4 jobs (on its own
# single-node cluster under a temporary directory; the committed report is kept): every chunk
# size's summary.csv equals the local sweep's.
#   tests/slurm/overhead_test.sh EXE
set -euo pipefail
cd "$(dirname "$0")/../.."
so=$(mktemp -d)
trap 'rm -rf "$so"' EXIT
N=4 OUT=$so EXE=$1 scripts/slurm_overhead.sh > /dev/null
if [ "$(grep -c '^| Slurm, chunk [0-9]* | .* | yes |$' "$so/report.md")" -ne 3 ]; then
  cat "$so/report.md" >&2
  echo "overhead_test: scripts/slurm_overhead.sh: expected 3 Slurm rows equal to the local sweep" >&2
  exit 1
fi
echo "slurm_test: ok: scripts/slurm_overhead.sh, 4 jobs: chunks 1, 5, 20 give the local summary.csv"
