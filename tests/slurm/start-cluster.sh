#!/usr/bin/env bash
# Starts a one-machine Slurm cluster (munged, slurmctld, slurmd) with every file under DIR:
#   tests/slurm/start-cluster.sh DIR
# Idempotent: a cluster already answering from DIR is left running. On success it prints the
# SLURM_CONF line to export and how to stop the cluster, and exits 0. When a daemon cannot
# start it prints why (with the tail of its log) and exits 1; without the Slurm or munge
# programs it exits 2. The node is NodeName=localhost with the machine's CPUs (as slurmd -C
# counts them), no accounting, no cgroups (proctrack/linuxproc, task/none): what a container
# without systemd allows. Ports: $CHUTE_SLURM_PORT (slurmctld, default 6817) and the next
# one (slurmd).
set -euo pipefail

die() {
  echo "start-cluster: $*" >&2
  exit 1
}

[ $# -eq 1 ] || { echo "usage: $0 DIR" >&2; exit 2; }
mkdir -p "$1"
DIR="$(cd "$1" && pwd)"
CONF="$DIR/slurm.conf"
export SLURM_CONF="$CONF"
CTLD_PORT="${CHUTE_SLURM_PORT:-6817}"
SLURMD_PORT=$((CTLD_PORT + 1))

for prog in munged slurmctld slurmd scontrol sbatch squeue; do
  command -v "$prog" >/dev/null 2>&1 || [ -x "/usr/sbin/$prog" ] || {
    echo "start-cluster: $prog is not installed (Debian: apt-get install slurm-wlm munge)" >&2
    exit 2
  }
done
PATH="$PATH:/usr/sbin"
# one start at a time per DIR (tests start it from several processes)
exec 9>"$DIR/.start.lock"
flock 9

print_usage() {
  cat <<EOF
start-cluster: Slurm is up in $DIR (partition debug, node localhost)
  export SLURM_CONF=$CONF
  stop it:  $DIR/stop-cluster.sh
EOF
}

alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

if alive "$DIR/munged.pid" && alive "$DIR/slurmctld.pid" && alive "$DIR/slurmd.pid" &&
  scontrol ping 2>/dev/null | grep -q UP; then
  print_usage
  exit 0
fi

mkdir -p "$DIR/munge" "$DIR/state" "$DIR/spool" "$DIR/log"
chmod 0700 "$DIR/munge"
USER_NAME="$(id -un)"

# munge: a generated key, its socket under DIR
if [ ! -s "$DIR/munge/munge.key" ]; then
  dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
  chmod 0400 "$DIR/munge/munge.key"
fi
SOCKET="$DIR/munge/munge.socket"
if [ "${#SOCKET}" -gt 100 ]; then  # a Unix socket's path has at most 107 bytes
  SOCKET="/tmp/chute-munge-$(printf %s "$DIR" | md5sum | cut -c1-12)/munge.socket"
  mkdir -p "$(dirname "$SOCKET")"
  chmod 0700 "$(dirname "$SOCKET")"
fi
if ! alive "$DIR/munged.pid"; then
  rm -f "$SOCKET" "$SOCKET.lock"
  munged 9>&- --force --key-file="$DIR/munge/munge.key" --socket="$SOCKET" --pid-file="$DIR/munged.pid" \
    --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge/munged.seed" ||
    die "munged did not start: $(tail -n 5 "$DIR/log/munged.log" 2>/dev/null)"
fi

CPUS="$(slurmd -C 2>/dev/null | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' | head -n 1)"
[ -n "$CPUS" ] || CPUS="$(nproc)"
MEM="$(slurmd -C 2>/dev/null | sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' | head -n 1)"
[ -n "$MEM" ] || MEM=1000

cat >"$CONF" <<EOF
# A one-machine cluster for chute's tests (tests/slurm/start-cluster.sh writes this file).
ClusterName=chute-test
SlurmctldHost=localhost
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=$USER_NAME
SlurmdUser=$USER_NAME
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=10
MinJobAge=600
SchedulerParameters=sched_interval=1
# time limits in this cluster are short: checked every 5 s rather than every 30 s
OverTimeLimit=0
MessageTimeout=10
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

if ! alive "$DIR/slurmctld.pid"; then
  slurmctld -i 9>&- >>"$DIR/log/slurmctld.out" 2>&1 ||
    die "slurmctld did not start: $(tail -n 5 "$DIR/log/slurmctld.log" "$DIR/log/slurmctld.out" 2>/dev/null)"
fi
if ! alive "$DIR/slurmd.pid"; then
  slurmd -N localhost 9>&- >>"$DIR/log/slurmd.out" 2>&1 ||
    die "slurmd did not start: $(tail -n 5 "$DIR/log/slurmd.log" "$DIR/log/slurmd.out" 2>/dev/null)"
fi

cat >"$DIR/stop-cluster.sh" <<EOF
#!/usr/bin/env bash
# Stops the cluster that start-cluster.sh started in $DIR (by its pid files).
for d in slurmd slurmctld munged; do
  f="$DIR/\$d.pid"
  if [ -s "\$f" ]; then kill "\$(cat "\$f")" 2>/dev/null || true; fi
done
EOF
chmod +x "$DIR/stop-cluster.sh"

# up: the controller answers and the node is idle
for _ in $(seq 1 60); do
  if scontrol ping 2>/dev/null | grep -q UP; then
    state="$(sinfo -h -n localhost -o %t 2>/dev/null || true)"
    case "$state" in
      idle* | mix* | alloc*) print_usage; exit 0 ;;
      down* | drain*) scontrol update NodeName=localhost State=RESUME >/dev/null 2>&1 || true ;;
    esac
  fi
  sleep 0.5
done
die "the cluster did not come up within 30 s (node state: $(sinfo -h -n localhost -o %T 2>/dev/null)); logs:
$(tail -n 5 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" 2>/dev/null)"
