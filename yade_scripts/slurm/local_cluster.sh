#!/usr/bin/env bash
# A one-node Slurm cluster on this machine (munged + slurmctld + slurmd, as root), for trying
# `sweep.py --slurm` and for its tests. Everything it writes is in one folder of its own:
#
#   yade_scripts/slurm/local_cluster.sh start|stop|status [DIR]
#
# DIR (default: $LOCAL_SLURM_DIR, else <repo>/.slurm-local) holds slurm.conf, a munge key and
# socket of its own (the system's munged, if any, is not used or touched), the controller state,
# the slurmd spool, pid files and logs. Then, in the shell that submits:
#
#   export SLURM_CONF=DIR/slurm.conf         (printed by start and status)
#
# start   is idempotent: starts only the daemons that are not running, then waits until the
#         node answers (sinfo shows it idle); exit 1 with the log tail if it does not.
# stop    cancels the cluster's jobs, then stops the three daemons by their pid files, and only
#         a pid whose command line is this cluster's (never a daemon it did not start).
# status  one line per daemon and the node's state; exit 0 when all three run, else 1.
#
# The daemons listen on 127.0.0.1 only (slurmctld port $LOCAL_SLURM_PORT, default 6817, and
# slurmd the next port). Partition `debug` (the default) holds the node: all its cores
# (CPUs from `slurmd -C`) and its memory less 10 %.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
CMD=${1:-}
DIR=${2:-${LOCAL_SLURM_DIR:-$REPO/.slurm-local}}
PORT=${LOCAL_SLURM_PORT:-6817}
CONF=$DIR/slurm.conf
SOCK=$DIR/munge/munge.socket
HOST=$(hostname -s)
me=local_cluster.sh

die() { echo "$me: $*" >&2; exit 1; }
usage() { echo "usage: $me start|stop|status [DIR]" >&2; exit 2; }
[ -n "$CMD" ] || usage
case $CMD in start|stop|status) ;; *) usage ;; esac

# pid of daemon $1 if its pid file names a live process of this cluster (its command line
# names this cluster's conf or munge socket), else nothing
ours() {
    local pidf=$DIR/run/$1.pid pid
    [ -f "$pidf" ] || return 0
    pid=$(cat "$pidf" 2>/dev/null) || return 0
    [[ $pid =~ ^[0-9]+$ ]] || return 0
    [ -r "/proc/$pid/cmdline" ] || return 0
    if tr '\0' ' ' <"/proc/$pid/cmdline" | grep -qF -e "$CONF" -e "$SOCK"; then echo "$pid"; fi
}

node_state() {   # the node's state as sinfo prints it (idle, alloc, down*, ...), or nothing
    SLURM_CONF=$CONF timeout 10 sinfo -h -n "$HOST" -o %t 2>/dev/null | head -1 || true
}

write_conf() {
    local hw cpus mem
    hw=$(slurmd -C | head -1)
    cpus=$(sed -n 's/.* CPUs=\([0-9]*\).*/\1/p' <<<"$hw")
    mem=$(sed -n 's/.* RealMemory=\([0-9]*\).*/\1/p' <<<"$hw")
    [ -n "$cpus" ] && [ -n "$mem" ] || die "cannot read this machine's CPUs and memory from 'slurmd -C': $hw"
    local node=${hw% RealMemory=*}
    cat >"$CONF.new" <<EOF
# Written by yade_scripts/slurm/local_cluster.sh: a one-node cluster on $HOST, loopback only.
ClusterName=silo-local
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/run/slurmctld.pid
SlurmdPidFile=$DIR/run/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
SlurmdTimeout=30
KillWait=5
MinJobAge=60
$node RealMemory=$((mem * 9 / 10)) NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
    mv "$CONF.new" "$CONF"
}

start() {
    [ "$(id -u)" = 0 ] || die "start needs root (slurmd and munged run as root here)"
    for b in munged mungekey slurmctld slurmd sinfo; do
        command -v $b >/dev/null || die "$b not found: install slurm-wlm and munge (make slurm-setup)"
    done
    mkdir -p "$DIR"/{munge,state,spool,run,log}
    chmod 700 "$DIR" "$DIR/munge"
    [ -f "$DIR/munge/munge.key" ] || mungekey --create --keyfile="$DIR/munge/munge.key"
    # (re)written while no daemon of this cluster runs; kept as it is while one does
    [ -n "$(ours munged)$(ours slurmctld)$(ours slurmd)" ] && [ -f "$CONF" ] || write_conf
    export SLURM_CONF=$CONF
    if [ -z "$(ours munged)" ]; then
        munged --force --key-file="$DIR/munge/munge.key" --socket="$SOCK" --pid-file="$DIR/run/munged.pid" \
            --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge/munged.seed" \
            || die "munged did not start; see $DIR/log/munged.log"
    fi
    [ -n "$(ours slurmctld)" ] || slurmctld -f "$CONF" || die "slurmctld did not start; see $DIR/log/slurmctld.log"
    [ -n "$(ours slurmd)" ] || slurmd -f "$CONF" || die "slurmd did not start; see $DIR/log/slurmd.log"
    local state="" i
    for i in $(seq 60); do
        state=$(node_state)
        case $state in idle|mix|alloc|comp) break ;; esac
        sleep 0.5
    done
    case $state in
        idle|mix|alloc|comp) ;;
        *) for f in slurmctld slurmd munged; do echo "--- $DIR/log/$f.log" >&2; tail -n 5 "$DIR/log/$f.log" >&2 || true; done
           die "the node $HOST is not up after 30 s (sinfo: '${state:-no answer}')" ;;
    esac
    echo "$me: running in $DIR: node $HOST $state, partition debug, controller 127.0.0.1:$PORT"
    echo "export SLURM_CONF=$CONF"
}

stop() {
    local any=""
    if [ -n "$(ours slurmctld)" ]; then        # the cluster's jobs first: their steps outlive slurmd
        local jobs i
        jobs=$(SLURM_CONF=$CONF timeout 10 squeue -h -o %i 2>/dev/null || true)
        if [ -n "$jobs" ]; then
            # shellcheck disable=SC2086
            SLURM_CONF=$CONF scancel $jobs 2>/dev/null || true
            for i in $(seq 40); do
                [ -z "$(SLURM_CONF=$CONF timeout 10 squeue -h -o %i 2>/dev/null || true)" ] && break
                sleep 0.5
            done
            echo "$me: cancelled job(s) $(echo $jobs)"
        fi
    fi
    for d in slurmd slurmctld munged; do
        local pid i
        pid=$(ours $d)
        if [ -z "$pid" ]; then rm -f "$DIR/run/$d.pid"; continue; fi
        any=1
        kill -TERM "$pid" 2>/dev/null || true
        for i in $(seq 50); do [ -d "/proc/$pid" ] || break; sleep 0.2; done
        if [ -d "/proc/$pid" ]; then kill -KILL "$pid" 2>/dev/null || true; fi
        rm -f "$DIR/run/$d.pid"
        echo "$me: stopped $d (pid $pid)"
    done
    [ -n "$any" ] || echo "$me: not running in $DIR"
}

status() {
    local up=0 d pid
    for d in munged slurmctld slurmd; do
        pid=$(ours $d)
        if [ -n "$pid" ]; then echo "$d: running (pid $pid)"; up=$((up + 1)); else echo "$d: not running"; fi
    done
    if [ $up = 3 ]; then
        echo "node $HOST: $(node_state)"
        echo "export SLURM_CONF=$CONF"
        return 0
    fi
    return 1
}

$CMD
