#!/usr/bin/env bash
# Issue 37, item 6: does Dropout MPC help a model that misses the dynamics? The simulated Jackal
# with a first-order actuator lag, tau = (0.1 s on v, 0.35 s on omega): the Warthog's fits (fit-plant
# --lag on the shipped log gives 0.097 s for v; the yaw pole on the unseen session gives 0.34 s).
# Data from that plant (configs/datagen_lag.json: 10 Hz, 44000 examples with the previous rates),
# three networks of the default recipe (body frame, 30 sigmoid units, dropout 0.2):
#   kinematic        configs/train.json                        inputs (v, omega): misses the lag
#   velocity         configs/train_lag_velocity.json           inputs (v, omega, v_b, omega_b)
#   velocity_scarce  configs/train_lag_velocity_scarce.json    the same on 5 % of the rows
# Each over the goal set x seeds 0-19 (SEEDS=0-1 for a quick look) on the lagged plant: neural MPC
# and Dropout MPC at lambda 0.7 and 0.5 (box_ddp, the default), and oracle_mpc, which predicts
# with the plant's own lag (LagUnicycleDynamics: beside a velocity-state network).
#   results/study_lag/report.md  (committed)      results/study_lag/runs/  (not committed)
#   scripts/study_lag.sh                 locally (2 worker processes)
#   scripts/study_lag.sh --slurm [-- SBATCH_OPTIONS...]   through scripts/slurm_sweep.sh (docs/slurm.md)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
source "$(dirname "$0")/stamp.sh"
source scripts/study_common.sh
study_args study_lag "$@"
build_tool
out=${OUT:-results/study_lag}
runs=$out/runs
rm -rf "$runs"
mkdir -p "$runs/models"
m=$runs/models
$exe generate-data --config configs/datagen_lag.json --out "$m/data.csv" > "$m/data.txt"
$exe train --config configs/train.json --data "$m/data.csv" --out "$m/kinematic.json" > "$m/kinematic.txt" 2>&1
$exe train --config configs/train_lag_velocity.json --data "$m/data.csv" --out "$m/velocity.json" > "$m/velocity.txt" 2>&1
$exe train --config configs/train_lag_velocity_scarce.json --data "$m/data.csv" --out "$m/velocity_scarce.json" \
  > "$m/velocity_scarce.txt" 2>&1
lag_models="$m/kinematic.json,$m/velocity.json,$m/velocity_scarce.json"
common=(--config configs/goal_set.json --seeds "${SEEDS:-0-19}" --set scenario.max_time=15
  --set 'plant.time_constant=[0.1,0.35]')
sweep lambda_0.7 --grid "model.weights=$lag_models" --set 'controllers=["neural_mpc","dropout_mpc"]'
sweep lambda_0.5 --grid "model.weights=$lag_models" --set 'controllers=["dropout_mpc"]' --set ensemble.lambda=0.5
sweep oracle --set "model.weights=$m/velocity.json" --set 'controllers=["oracle_mpc"]'
{ stamp "scripts/study_lag.sh"; echo; /usr/bin/python3 scripts/study_lag_report.py "$runs"; } > "$out/report.md"
echo "study_lag: wrote $out/report.md"
