# Sourced by the scripts whose reports are committed: `stamp COMMAND START` prints a report's first
# line, the command that regenerates it, today's date, the commit it ran at (marked when the tree
# had changes) and the seconds since START (date +%s).
stamp() {
  local commit
  commit=$(git rev-parse --short HEAD)
  git diff --quiet HEAD -- src include scripts configs data 2>/dev/null || commit="$commit + uncommitted changes"
  echo "Regenerate with \`$1\`: run $(date +%F) at commit $commit, $(( $(date +%s) - $2 )) s on this 2-core machine."
}
