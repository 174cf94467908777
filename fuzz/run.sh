#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (+ ASan/UBSan) into build-fuzz/ and runs each for a
# bounded time from the seed corpus in fuzz/corpus/. Fails if any target crashes or hangs.
#   fuzz/run.sh [seconds per target, default 60]
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-60}"
scripts/setup.sh --with-fuzz
# -O1 -g1, as the sanitizer suite's build (OSS-Fuzz builds its targets at -O1 too): at -O2 the
# sanitized library takes far longer to compile and the fuzzing gains little. Ninja, as there.
if [ -f build-fuzz/CMakeCache.txt ] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$' build-fuzz/CMakeCache.txt; then
  rm -rf build-fuzz
fi
cmake -G Ninja -S . -B build-fuzz -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1" -DCMAKE_CXX_COMPILER=clang++ \
  -DDROPOUT_MPC_FUZZ=ON >/dev/null
cmake --build build-fuzz -j"${JOBS:-2}" --target fuzz_config fuzz_weights fuzz_csv
# One target for secs seconds, its summary lines into build-fuzz/fuzz_<target>.log.
fuzz_one() {
  local target=$1 work="build-fuzz/corpus_$1"
  mkdir -p "$work"
  rm -f "build-fuzz/crash_${target}_"*  # artifacts of an earlier run
  # -timeout: one input taking > 10 s is a hang; -rss_limit_mb bounds memory.
  "./build-fuzz/fuzz_${target}" "$work" "fuzz/corpus/${target}" -max_total_time="$secs" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="build-fuzz/crash_${target}_" 2>&1 |
    grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|==[0-9]+==ERROR|SUMMARY|Done)" > "build-fuzz/fuzz_${target}.log" || true
}
# All three at once (one process each, on the machine's two cores: each gets about 2/3 of one;
# in two rounds the third ran alone on one core while the other idled).
pids=()
for target in config weights csv; do
  echo "fuzz/run.sh: fuzz_${target} for ${secs} s"
  fuzz_one "$target" &
  pids+=($!)
done
wait "${pids[@]}"
for target in config weights csv; do
  sed "s/^/fuzz_${target}: /" "build-fuzz/fuzz_${target}.log"
  if ls build-fuzz/crash_${target}_* >/dev/null 2>&1; then
    echo "fuzz/run.sh: fuzz_${target} found a crash: $(ls build-fuzz/crash_${target}_*)" >&2
    exit 1
  fi
done
echo "fuzz/run.sh: no crash or hang in 3 targets x ${secs} s"
