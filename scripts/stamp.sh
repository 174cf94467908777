# shellcheck shell=bash disable=SC2034  # exe, sim, goal_set and stamp_commit are for the scripts that source this
# The shared preamble of the report scripts, sourced first thing as
#   cd "$(dirname "$0")/.." && source scripts/stamp.sh
# It moves to the repository root and records when the script started and the commit it runs at
# (marked when the tree already had changes then: the script's own outputs, written later, do
# not count). `stamp COMMAND` prints a report's first line: the command that regenerates it,
# today's date, that commit and the seconds since the start. `build_tool [SETUP_OPTIONS]` installs
# what is missing, builds, and sets exe to the executable (EXE, when set, is used as it is and
# nothing is built). `jackal_sim` sets sim to the shipped recipe's training data,
# data/jackal_sim.csv, generated bit for bit (configs/datagen.json) when missing: into data/, or
# into OUT when that is set (a quick look writes nothing outside OUT). goal_set: the closed-loop
# goal set, configs/goal_set.json (GOAL_SET: another). `seed_list A-B` prints the seeds A..B.
cd "$(dirname "${BASH_SOURCE[0]}")/.." || exit 2
stamp_start=$(date +%s)
stamp_commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- src include scripts configs data 2>/dev/null || stamp_commit="$stamp_commit + uncommitted changes"
stamp() {
  echo "Regenerate with \`$1\`: run $(date +%F) at commit $stamp_commit, $(( $(date +%s) - stamp_start )) s on this 2-core machine."
}
build_tool() {
  if [ -n "${EXE:-}" ]; then
    exe=$EXE
    return
  fi
  scripts/setup.sh "$@" >/dev/null
  scripts/build.sh >/dev/null
  exe=./build/dropout_mpc
}
goal_set=${GOAL_SET:-configs/goal_set.json}
seed_list() { seq "${1%-*}" "${1#*-}"; }
jackal_sim() {
  sim=data/jackal_sim.csv
  [ -f "$sim" ] && return
  [ -n "${OUT:-}" ] && sim=$OUT/jackal_sim.csv && mkdir -p "$OUT"
  [ -f "$sim" ] || "$exe" generate-data --config configs/datagen.json --out "$sim"
}
