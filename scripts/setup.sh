#!/usr/bin/env bash
# Installs the Debian packages dropout_mpc needs, only those missing (idempotent).
#   scripts/setup.sh               build, test and plotting dependencies (the Python package's too:
#                                  pybind11-dev, python3-dev, python3-pytest, python3-pandas; and
#                                  the scripts' lint test's shellcheck; the style test's
#                                  clang-format-14, black and flake8)
#   scripts/setup.sh --with-torch  also python3-torch, for the PyTorch interop test and scripts
#   scripts/setup.sh --with-fuzz   also clang and its sanitizer/libFuzzer runtime, for fuzz/run.sh
#   scripts/setup.sh --with-slurm  also munge and Slurm (controller, node daemon, client), for
#                                  tests/slurm/slurm_test.sh's single-node cluster and scripts/slurm_sweep.sh
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
pkgs=(g++ make cmake ninja-build libeigen3-dev libnlopt-cxx-dev libcli11-dev nlohmann-json3-dev libgtest-dev
      libbenchmark-dev python3 python3-numpy python3-scipy python3-matplotlib parallel
      pybind11-dev python3-dev python3-pytest python3-pandas shellcheck clang-format-14 black flake8)
for arg in "$@"; do
  case "$arg" in
    --with-torch) pkgs+=(python3-torch) ;;
    --with-fuzz) pkgs+=(clang libclang-rt-14-dev) ;;
    --with-slurm) pkgs+=(munge slurmctld slurmd slurm-client) ;;
    *) echo "setup.sh: unknown option '$arg' (known: --with-torch, --with-fuzz, --with-slurm)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup.sh: all ${#pkgs[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "setup.sh: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
