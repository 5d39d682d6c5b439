#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for testing the sweeps' Slurm path (the CI
# does; see ../shared/notes/slurm-single-node.md for the facts it was built from):
#
#   scripts/slurm/local-cluster.sh start DIR   install what is missing (Debian's slurmctld,
#                                              slurmd, slurm-client, munge; needs root),
#                                              start munged, slurmctld and slurmd with their
#                                              state, logs and pid files in DIR, wait for the
#                                              node; prints `export SLURM_CONF=DIR/slurm.conf`
#   scripts/slurm/local-cluster.sh stop DIR    stop the daemons it started (by their pids in
#                                              DIR; nothing else is touched)
#
# Without systemd the packages start nothing, so nothing else runs a daemon here. A munged
# that was already running (its pid file in /run/munge) is used and left running.
set -euo pipefail
verb=${1:?start or stop}
dir=$(realpath -m "${2:?a directory for the state of the cluster}")
host=$(hostname -s)

stop_pid() {
  local f=$1 pid
  [ -s "$f" ] || return 0
  pid=$(cat "$f")
  if kill -0 "$pid" 2> /dev/null; then
    kill "$pid" 2> /dev/null || true
    for _ in $(seq 1 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2> /dev/null || true
  fi
  rm -f "$f"
}

if [ "$verb" = stop ]; then
  if [ -f "$dir/slurm.conf" ] && [ -s "$dir/slurmctld.pid" ]; then
    SLURM_CONF="$dir/slurm.conf" scontrol shutdown > /dev/null 2>&1 || true
  fi
  stop_pid "$dir/slurmd.pid"
  stop_pid "$dir/slurmctld.pid"
  stop_pid "$dir/munged.pid"
  exit 0
fi
[ "$verb" = start ] || { echo "$0: start or stop, not $verb" >&2; exit 2; }

missing=()
for b in slurmctld slurmd sbatch munged; do command -v "$b" > /dev/null || missing+=("$b"); done
if [ "${#missing[@]}" -gt 0 ]; then
  if [ "$(id -u)" != 0 ] || ! command -v apt-get > /dev/null; then
    echo "$0: ${missing[*]} missing; install slurmctld slurmd slurm-client munge (needs root and apt)" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    slurmctld slurmd slurm-client munge > "$dir.apt.log" 2>&1 \
    || { echo "$0: apt-get install failed, see $dir.apt.log" >&2; exit 1; }
fi
mkdir -p "$dir/state" "$dir/spool" "$dir/logs"

# munge: as the munge user, with its run directory and a key of its own.
if munge -n 2> /dev/null | unmunge > /dev/null 2>&1; then
  : # a munged is up already: use it
else
  install -d -o munge -g munge -m 0755 /run/munge
  if [ ! -s /etc/munge/munge.key ]; then
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  fi
  chown munge:munge /etc/munge/munge.key
  chmod 0400 /etc/munge/munge.key
  su -s /bin/sh munge -c munged 2> "$dir/logs/munged.err" \
    || { echo "$0: munged did not start: $(cat "$dir/logs/munged.err")" >&2; exit 1; }
  for _ in $(seq 1 50); do munge -n 2> /dev/null | unmunge > /dev/null 2>&1 && break; sleep 0.1; done
  cp /run/munge/munged.pid "$dir/munged.pid"
fi

cat > "$dir/slurm.conf" <<CONF
ClusterName=pamtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MailProg=/bin/true
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/logs/slurmctld.log
SlurmdLogFile=$dir/logs/slurmd.log
SlurmctldPort=${SLURMCTLD_PORT:-6817}
SlurmdPort=${SLURMD_PORT:-6818}
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -i -f "$SLURM_CONF"
slurmd -N "$host" -f "$SLURM_CONF"
for _ in $(seq 1 100); do
  sinfo -h -o %t 2> /dev/null | grep -q idle && break
  sleep 0.1
done
if ! sinfo -h -o %t 2> /dev/null | grep -q idle; then
  echo "$0: the node did not come up; see $dir/logs" >&2
  exit 1
fi
echo "export SLURM_CONF=$SLURM_CONF"
