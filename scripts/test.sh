#!/usr/bin/env bash
# The test command: install what is missing, build, run the whole GoogleTest suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh
cd build && ctest --output-on-failure -j"${JOBS:-2}"
