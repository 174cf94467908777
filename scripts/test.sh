#!/usr/bin/env bash
# The test command: install what is missing, build, run the whole GoogleTest suite; then sweeps
# on a real single-node Slurm cluster (tests/slurm/slurm_test.sh); then the same suite under
# AddressSanitizer + UndefinedBehaviorSanitizer; then each libFuzzer target briefly.
#   scripts/test.sh           all four stages (what CI runs)
#   scripts/test.sh --quick   the first stage only
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
# --with-torch: CI skips no test, and the PyTorch interop test needs python3-torch.
# --with-slurm: munge and Slurm's daemons and client, for the Slurm stage.
extra=(--with-fuzz --with-slurm)
[ $quick -eq 0 ] || extra=()
scripts/setup.sh --with-torch "${extra[@]}"
start=$(date +%s)
scripts/build.sh
rm -f build/pytest_*.xml  # written afresh by the Python tests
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
# The Python side's own count: ctest's python_package and python_scripts_1/_2 run pytest, which writes
# build/pytest_*.xml.
pytest_totals() {
  local xs=(build/pytest_*.xml)
  [ -f "${xs[0]}" ] || { echo "not run"; return; }
  a() { cat "${xs[@]}" | grep -o "<testsuite [^>]*" | grep -o " $1=\"[0-9]*\"" | tr -dc '0-9\n' | awk '{s += $1} END {print s + 0}'; }
  echo "$(( $(a tests) - $(a failures) - $(a errors) - $(a skipped) )) passed, $(( $(a failures) + $(a errors) )) failed, $(a skipped) skipped"
}
echo "test.sh: stage 1 (Release suite) passed after $(( $(date +%s) - start )) s"
echo "test.sh: Python (pytest, part of stage 1): $(pytest_totals)"
if [ $quick -eq 1 ]; then echo "tests: $(totals); Python (pytest): $(pytest_totals)"; exit 0; fi
tests/slurm/slurm_test.sh build/dropout_mpc | tee -a "$log"
tests/slurm/overhead_test.sh build/dropout_mpc | tee -a "$log"
slurm_checks=$(grep -c '^slurm_test: ok:' "$log")
echo "test.sh: stage 2 (Slurm) passed after $(( $(date +%s) - start )) s"
# -O1: sanitizer builds of the Eigen-heavy sources at -O2 take three times longer to compile.
# Ninja: the tests' sources compile while the library's last ones do (make waits for the library
# and the CLI first); no benchmarks (they are not tests). A build-asan/ configured with another
# generator is made afresh.
if [ -f build-asan/CMakeCache.txt ] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' build-asan/CMakeCache.txt; then
  rm -rf build-asan
fi
cmake -G Ninja -S . -B build-asan -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1" -DDROPOUT_MPC_SANITIZE=ON \
  -DDROPOUT_MPC_BENCH=OFF >/dev/null
cmake --build build-asan -j"${JOBS:-2}"
(cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
   ctest --output-on-failure -j"${JOBS:-2}") | tee -a "$log"
echo "test.sh: stage 3 (ASan + UBSan suite) passed after $(( $(date +%s) - start )) s"
# 20 s a target keeps CI under 30 minutes (FUZZ_SECONDS: longer).
fuzz/run.sh "${FUZZ_SECONDS:-20}"
echo "test.sh: stage 4 (fuzzing) passed after $(( $(date +%s) - start )) s"
echo "tests: $(totals); Python (pytest): $(pytest_totals); Slurm stage: $slurm_checks checks passed"
