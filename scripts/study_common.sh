# shellcheck shell=bash disable=SC2034,SC2154  # shares variables with the scripts that source it
# Sourced by the study scripts (study_overfit, study_obstacles, study_lag) after stamp.sh:
#   study_setup NAME "$@"  study_args, build_tool, then out (OUT, default results/NAME), runs
#                          ($out/runs, emptied: sweeps resume finished jobs, and a changed model
#                          or build must be rerun) and start (the time in seconds)
#   study_args NAME "$@"   parses [--slurm [-- SBATCH_OPTIONS...]] into slurm and sbatch_opts
#   models                 the shipped model and the zoo, comma-separated, for --grid model.weights=
#                          (MODELS: another list)
#   sweep NAME ARGS...     one sweep into $runs/NAME (log $runs/NAME.txt) with the caller's common
#                          array and $exe: locally with 2 jobs, or through scripts/slurm_sweep.sh
#                          (CHUNK jobs per array task, default 50; at most MAX_RUNNING tasks at once if set)
study_args() {
  study_name=$1
  shift
  slurm=0
  sbatch_opts=()
  if [ "${1:-}" = "--slurm" ]; then
    slurm=1
    shift
    [ "${1:-}" != "--" ] || shift
    sbatch_opts=("$@")
  elif [ $# -gt 0 ]; then
    echo "$study_name.sh: unknown argument '$1' (known: --slurm [-- SBATCH_OPTIONS...])" >&2
    exit 2
  fi
}
study_setup() {
  study_args "$@"
  build_tool
  out=${OUT:-results/$study_name}
  runs=$out/runs
  rm -rf "$runs"
  mkdir -p "$runs"
  start=$(date +%s)
}
models=data/jackal_mlp.json
for m in paper scarce_01 scarce_05 scarce_20 forward_only overtrained unbiased raw_theta; do models+=",data/zoo/$m.json"; done
models=${MODELS:-$models}
sweep() {  # name, args...
  local name=$1
  shift
  echo "$study_name: sweep $name" >&2
  if [ "$slurm" -eq 1 ]; then
    scripts/slurm_sweep.sh --wait --chunk "${CHUNK:-50}" ${MAX_RUNNING:+--max-running "$MAX_RUNNING"} --exe "$exe" \
      "${common[@]}" "$@" --out "$runs/$name" -- "${sbatch_opts[@]}" > "$runs/$name.txt"
  else
    "$exe" sweep "${common[@]}" --jobs 2 "$@" --out "$runs/$name" > "$runs/$name.txt"
  fi
}
