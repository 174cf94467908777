#!/usr/bin/env bash
# The style check (issue 48): C++ by clang-format-14 (.clang-format), Python by black and flake8
# (pyproject.toml, .flake8), no Python function over 80 lines and no `global`. Prints every file
# that does not follow it and exits 1; run by the test suite (tests/python/test_scripts.py). Fix a
# file with `clang-format-14 -i F` or `black F`.
#   scripts/lint.sh           the repository's C++ and Python sources
#   scripts/lint.sh FILE...   those files only (by their extension)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
if [ $# -gt 0 ]; then
  files=("$@")
else
  mapfile -t files < <(find src include tests fuzz bench python examples scripts \
    -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.py' \) | sort)
fi
cxx=() py=()
for f in "${files[@]}"; do
  case "$f" in
    *.cpp | *.hpp | *.h) cxx+=("$f") ;;
    *.py) py+=("$f") ;;
  esac
done
bad=0
if [ ${#cxx[@]} -gt 0 ]; then
  if ! err=$(clang-format-14 --style="file:$root/.clang-format" --dry-run --Werror "${cxx[@]}" 2>&1); then
    sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/lint: not clang-formatted: \1/p' <<<"$err" | uniq
    bad=1
  fi
fi
if [ ${#py[@]} -gt 0 ]; then
  if ! black --config "$root/pyproject.toml" --check -q "${py[@]}" 2>/dev/null; then
    black --config "$root/pyproject.toml" --check "${py[@]}" 2>&1 | sed -n 's/^would reformat /lint: not black-formatted: /p' || true
    bad=1
  fi
  flake8 --config "$root/.flake8" "${py[@]}" | sed 's/^/lint: /' || bad=1
  # No Python function over 80 lines, and no `global` (issue 48): a report is a few functions of
  # its data, not one long main over module state.
  /usr/bin/python3 - "${py[@]}" <<'PY' || bad=1
import ast
import sys

bad = 0
for path in sys.argv[1:]:
    for node in ast.walk(ast.parse(open(path).read(), path)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 80:
            print(f"lint: {path}:{node.lineno}: {node.name} is {node.end_lineno - node.lineno + 1} lines (at most 80)")
            bad = 1
        if isinstance(node, ast.Global):
            print(f"lint: {path}:{node.lineno}: global {', '.join(node.names)}")
            bad = 1
sys.exit(bad)
PY
fi
[ $bad -eq 0 ] && echo "lint: ${#cxx[@]} C++ and ${#py[@]} Python files follow the style"
exit $bad
