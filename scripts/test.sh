#!/usr/bin/env bash
# The test command: install what is missing, build, run the whole GoogleTest suite; then the same
# suite under AddressSanitizer + UndefinedBehaviorSanitizer; then each libFuzzer target briefly.
#   scripts/test.sh           all three stages (what CI runs)
#   scripts/test.sh --quick   the first stage only
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
# --with-torch: CI skips no test, and the PyTorch interop test needs python3-torch.
scripts/setup.sh --with-torch $([ $quick -eq 0 ] && echo --with-fuzz)
start=$(date +%s)
scripts/build.sh
log=$(mktemp)
trap 'rm -f "$log"' EXIT
(cd build && ctest --output-on-failure -j"${JOBS:-2}") | tee -a "$log"
# Totals of every ctest run above, for the closing line.
totals() {
  local skipped
  skipped=$(grep -c '(Skipped)' "$log" || true)
  sed -n 's/.*tests passed, \([0-9]*\) tests failed out of \([0-9]*\).*/\1 \2/p' "$log" |
    awk -v s="$skipped" '{f += $1; t += $2} END {print t - f - s " passed, " f " failed, " s " skipped"}'
}
echo "test.sh: stage 1 (Release suite) passed after $(( $(date +%s) - start )) s"
if [ $quick -eq 1 ]; then echo "tests: $(totals)"; exit 0; fi
# -O1: sanitizer builds of the Eigen-heavy sources at -O2 take three times longer to compile.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1" -DDROPOUT_MPC_SANITIZE=ON >/dev/null
cmake --build build-asan -j"${JOBS:-2}"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
   ctest --output-on-failure -j"${JOBS:-2}") | tee -a "$log"
echo "test.sh: stage 2 (ASan + UBSan suite) passed after $(( $(date +%s) - start )) s"
scripts/fuzz.sh "${FUZZ_SECONDS:-30}"
echo "test.sh: stage 3 (fuzzing) passed after $(( $(date +%s) - start )) s"
echo "tests: $(totals)"
