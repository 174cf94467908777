# shellcheck shell=bash
# Sourced by tests/slurm/slurm_test.sh: a single-node Slurm cluster (munged, slurmctld, slurmd) whose
# every file lives under one temporary directory, started in the foreground modes of the daemons
# so that their process ids are known, and stopped by those ids.
#   cluster_start DIR   writes DIR/slurm.conf from tests/slurm/slurm.conf.in, starts the three
#                       daemons, exports SLURM_CONF and waits until the node is idle
#   cluster_stop DIR    kills the daemons by the pids recorded in DIR/pids (TERM, then KILL)

cluster_start() {
  local dir=$1 conf_in port
  conf_in="$(dirname "${BASH_SOURCE[0]}")/slurm.conf.in"
  mkdir -p "$dir"/{key,munge,state,spool,run,log}
  : > "$dir/pids"
  chmod 700 "$dir/key"
  chmod 711 "$dir/munge"
  head -c 1024 /dev/urandom > "$dir/key/munge.key"
  chmod 400 "$dir/key/munge.key"
  # Two free TCP ports for slurmctld and slurmd (a system Slurm keeps its own 6817/6818).
  read -r port < <(python3 -c 'import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*(x.getsockname()[1] for x in s))')
  local ctld_port=${port% *} d_port=${port#* }
  sed -e "s|@DIR@|$dir|g" -e "s|@HOST@|$(hostname -s)|g" -e "s|@USER@|$(id -un)|g" -e "s|@CPUS@|$(nproc)|g" \
      -e "s|@CTLD_PORT@|$ctld_port|g" -e "s|@D_PORT@|$d_port|g" "$conf_in" > "$dir/slurm.conf"
  export SLURM_CONF=$dir/slurm.conf
  munged -F -f --socket="$dir/munge/munge.socket" --key-file="$dir/key/munge.key" --pid-file="$dir/run/munged.pid" \
         --log-file="$dir/log/munged.log" --seed-file="$dir/key/munged.seed" > "$dir/log/munged.out" 2>&1 &
  echo "munged $!" >> "$dir/pids"
  local i
  for (( i = 0; i < 100; i++ )); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
  slurmctld -D -i -f "$SLURM_CONF" > "$dir/log/slurmctld.out" 2>&1 &
  echo "slurmctld $!" >> "$dir/pids"
  slurmd -D -f "$SLURM_CONF" > "$dir/log/slurmd.out" 2>&1 &
  echo "slurmd $!" >> "$dir/pids"
  for (( i = 0; i < 300; i++ )); do
    [ "$(sinfo -h -N -o %t 2>/dev/null)" = "idle" ] && return 0
    sleep 0.1
  done
  echo "cluster: the node did not come up within 30 s; logs under $dir/log:" >&2
  tail -n 5 "$dir"/log/*.out "$dir"/log/*.log >&2 || true
  return 1
}

cluster_stop() {
  local dir=$1 name pid i
  [ -f "$dir/pids" ] || return 0
  # Reverse order: slurmd, slurmctld, munged.
  tac "$dir/pids" | while read -r name pid; do kill -TERM "$pid" 2>/dev/null || true; done
  tac "$dir/pids" | while read -r name pid; do
    for (( i = 0; i < 50; i++ )); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "cluster: $name (pid $pid) did not stop on TERM; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  done
  rm -f "$dir/pids"
}
