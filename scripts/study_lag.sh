#!/usr/bin/env bash
# Issue 37, item 6: does Dropout MPC help a model that misses the dynamics? The simulated Jackal
# with a first-order actuator lag at two strengths the Warthog's fits support: tau = 0.1 s on v
# (fit-plant --lag on the shipped log before issue 50: 0.097 s) and, on omega, 0.35 s (the yaw pole
# on the Warthog session the project never trained on: 0.34 s) or 1.0 s (fit-plant --lag before
# issue 50: 1.024 s; since issue 50 fit-plant reports the log's lag as not identified, heading
# 1.8-30 s: results/plant_identification/report.md). Per lag, data from that plant (configs/datagen_lag.json with its time constants: 10 Hz,
# 44000 examples with the previous rates) and three networks of the default recipe (body frame,
# 30 sigmoid units, dropout 0.2):
#   kinematic        configs/train.json                        inputs (v, omega): misses the lag
#   velocity         configs/train_lag_velocity.json           inputs (v, omega, v_b, omega_b)
#   velocity_scarce  configs/train_lag_velocity_scarce.json    the same on 5 % of the rows
# Each over the goal set x seeds 0-19 (SEEDS=0-1 for a quick look; OUT, GOAL_SET and EPOCHS narrow it
# further) on that plant: neural MPC and
# Dropout MPC at lambda 0.7 and 0.5 (box_ddp, the default), and oracle_mpc, which predicts with the
# plant's own lag (LagUnicycleDynamics: beside a velocity-state network).
#   results/study_lag/report.md  (committed)      results/study_lag/runs/  (not committed)
#   scripts/study_lag.sh                 locally (2 worker processes), about 5 min
#   scripts/study_lag.sh --slurm [-- SBATCH_OPTIONS...]   through scripts/slurm_sweep.sh (docs/slurm.md)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
source scripts/study_common.sh
study_setup study_lag "$@"
for tau_w in 0.35 1.0; do
  lag="[0.1,$tau_w]"
  m=$runs/tau_$tau_w/models
  mkdir -p "$m"
  /usr/bin/python3 -c 'import json, sys; c = json.load(open(sys.argv[1])); c["plant"]["time_constant"] = json.loads(sys.argv[2]); json.dump(c, open(sys.argv[3], "w"))' \
    configs/datagen_lag.json "$lag" "$m/datagen.json"
  $exe generate-data --config "$m/datagen.json" --out "$m/data.csv" > "$m/data.txt"
  for model in kinematic:configs/train.json velocity:configs/train_lag_velocity.json \
    velocity_scarce:configs/train_lag_velocity_scarce.json; do
    $exe train --config "${model#*:}" ${EPOCHS:+--epochs "$EPOCHS"} --data "$m/data.csv" --out "$m/${model%%:*}.json" > "$m/${model%%:*}.txt" 2>&1
  done
  lag_models="$m/kinematic.json,$m/velocity.json,$m/velocity_scarce.json"
  common=(--config "$goal_set" --seeds "${SEEDS:-0-19}" --set scenario.max_time=15
    --set "plant.time_constant=$lag")
  runs_all=$runs
  runs=$runs_all/tau_$tau_w
  sweep lambda_0.7 --grid "model.weights=$lag_models" --set 'controllers=["neural_mpc","dropout_mpc"]'
  sweep lambda_0.5 --grid "model.weights=$lag_models" --set 'controllers=["dropout_mpc"]' --set ensemble.lambda=0.5
  sweep oracle --set "model.weights=$m/velocity.json" --set 'controllers=["oracle_mpc"]'
  runs=$runs_all
done
{ stamp "scripts/study_lag.sh"; echo; /usr/bin/python3 scripts/tool.py study_lag "$runs/tau_0.35" "$runs/tau_1.0"; } \
  > "$out/report.md"
echo "study_lag: wrote $out/report.md"
