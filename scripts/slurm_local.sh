#!/usr/bin/env bash
# Throwaway single-node Slurm cluster on localhost, for the test suite.
#   scripts/slurm_local.sh available   exit 0 if slurmctld, slurmd, munged, sbatch exist
#   scripts/slurm_local.sh start DIR   start munged + slurmctld + slurmd under DIR (needs root);
#                                      then `source DIR/env.sh` to point Slurm clients at it
#   scripts/slurm_local.sh stop DIR    stop them again (idempotent)
# Everything (munge key and socket, config, state, logs, pids) lives under DIR: /etc/slurm,
# the system munge key and systemd are never touched, so clusters don't interfere.
set -euo pipefail

cmd="${1:-}"
dir="${2:-}"

# A pid is ours if it holds a file under DIR open (every daemon keeps its log open);
# guards against killing a reused pid, and finds the cluster's slurmstepd processes.
ours() {
  local fd
  for fd in /proc/"$1"/fd/*; do [[ "$(readlink "$fd" 2>/dev/null)" == "$dir/"* ]] && return 0; done
  return 1
}

stop() {
  local pids=() alive p f i
  if [ -f "$dir/pids" ]; then read -ra pids <"$dir/pids"; fi
  # Cancel jobs and let them drain while slurmd is up: killing slurmd under a running
  # job leaves its slurmstepd hanging.
  if [ ${#pids[@]} -gt 0 ] && ours "${pids[0]}"; then
    export SLURM_CONF="$dir/slurm.conf"
    timeout 5 scancel --quiet --user=root 2>/dev/null || true
    i=$((SECONDS + 10))
    while [ $SECONDS -lt $i ] && [ -n "$(timeout 2 squeue -h -o %i 2>/dev/null)" ]; do sleep 0.2; done
  fi
  if [ -f "$dir/munge/munged.pid" ]; then pids+=("$(cat "$dir/munge/munged.pid")"); fi
  for f in /proc/[0-9]*/comm; do  # stray slurmstepd of this cluster, if any
    p="${f#/proc/}" p="${p%/comm}"
    if [ "$(cat "$f" 2>/dev/null)" = slurmstepd ]; then pids+=("$p"); fi
  done
  for i in $(seq 60); do  # TERM now, KILL after 5 s, give up after 6 s
    alive=()
    for p in "${pids[@]}"; do if ours "$p"; then alive+=("$p"); fi; done
    [ ${#alive[@]} -eq 0 ] && break
    if [ "$i" -eq 1 ]; then kill -TERM "${alive[@]}" 2>/dev/null || true; fi
    if [ "$i" -eq 50 ]; then kill -KILL "${alive[@]}" 2>/dev/null || true; fi
    sleep 0.1
  done
  rm -f "$dir/pids"
}

fail() {
  echo "slurm_local: $*" >&2
  for log in "$dir"/log/*; do  # *.log, plus *.out: daemon stderr before the log is open
    if [ -s "$log" ]; then echo "--- tail $log" >&2; tail -n 20 "$log" >&2; fi
  done
  stop
  exit 1
}

# A port is free if nothing accepts a connection on it (bash /dev/tcp, no ss/netstat needed).
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

start() {
  [ "$(id -u)" -eq 0 ] || { echo "slurm_local: start needs root" >&2; exit 1; }
  local host ctld_port slurmd_port i p pids state=""
  host="$(hostname -s)"
  # Refuse a used DIR: fail() would otherwise stop the cluster already running there.
  if [ -e "$dir/pids" ] || [ -e "$dir/munge" ]; then echo "slurm_local: $dir is in use" >&2; exit 1; fi
  # munged runs as user munge and must traverse DIR; it refuses group/other-writable dirs.
  install -d -m 0755 "$dir" "$dir/state" "$dir/spool" "$dir/log"
  install -d -m 0755 -o munge -g munge "$dir/munge"
  mungekey --create --keyfile="$dir/munge/munge.key" || fail "mungekey failed"
  chown munge:munge "$dir/munge/munge.key"
  chmod 0400 "$dir/munge/munge.key"
  touch "$dir/log/munged.log" && chown munge:munge "$dir/log/munged.log"
  runuser -u munge -- munged --key-file="$dir/munge/munge.key" \
    --socket="$dir/munge/munge.socket" --pid-file="$dir/munge/munged.pid" \
    --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" ||
    fail "munged did not start"
  munge -n -S "$dir/munge/munge.socket" | unmunge -S "$dir/munge/munge.socket" >/dev/null ||
    fail "munged does not answer on $dir/munge/munge.socket"

  # Two adjacent free ports from a random base, so parallel clusters rarely collide.
  for i in $(seq 20); do
    ctld_port=$((20000 + RANDOM % 10000 * 2)) slurmd_port=$((ctld_port + 1))
    port_free "$ctld_port" && port_free "$slurmd_port" && break
    [ "$i" -eq 20 ] && fail "no free ports found"
  done

  cat >"$dir/slurm.conf" <<EOF
ClusterName=hazetest
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
# auth/munge and cred/munge both read the socket from AuthInfo.
AuthInfo=socket=$dir/munge/munge.socket
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
# No cgroups/accounting daemons: plain process tracking, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
# Schedule immediately; cancel jobs whose dependency can never be satisfied.
SchedulerParameters=batch_sched_delay=0
DependencyParameters=kill_invalid_depend
# Allocate cores only (not memory), so array tasks run side by side.
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
SlurmctldTimeout=10
SlurmdTimeout=10
NodeName=$host CPUs=$(nproc) RealMemory=1024 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

  nohup slurmctld -D -c -f "$dir/slurm.conf" >"$dir/log/slurmctld.out" 2>&1 &
  echo $! >"$dir/pids"
  nohup slurmd -D -f "$dir/slurm.conf" >"$dir/log/slurmd.out" 2>&1 &
  echo "$(cat "$dir/pids") $!" >"$dir/pids"
  printf 'export SLURM_CONF=%q\n' "$dir/slurm.conf" >"$dir/env.sh"

  for i in $(seq 150); do  # up to 30 s
    state="$(SLURM_CONF="$dir/slurm.conf" sinfo -h -o %t 2>/dev/null || true)"
    [ "$state" = idle ] && return 0
    read -ra pids <"$dir/pids"
    for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || fail "a slurm daemon exited (pid $p)"; done
    sleep 0.2
  done
  fail "node not idle after 30 s (sinfo state: '${state:-none}')"
}

case "$cmd" in
  available)
    missing=()
    for b in slurmctld slurmd munged sbatch; do
      command -v "$b" >/dev/null || [ -x "/usr/sbin/$b" ] || missing+=("$b")
    done
    [ ${#missing[@]} -eq 0 ] || { echo "slurm_local: missing ${missing[*]}" >&2; exit 1; }
    ;;
  start | stop)
    [ -n "$dir" ] || { echo "usage: $0 $cmd DIR" >&2; exit 2; }
    dir="$(realpath -m "$dir")"
    "$cmd"
    ;;
  *) echo "usage: $0 available | start DIR | stop DIR" >&2; exit 2 ;;
esac
