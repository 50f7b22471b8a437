#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for trying `esail sweep slurm --submit` on a
# workstation and for CI (tests/slurm_sweep.sh). Needs root and Debian's slurm-wlm and munge
# (`apt-get install -y slurm-wlm munge`).
#
#   scripts/slurm.sh up   [STATE_DIR]   start munged (unless one answers), slurmctld, slurmd
#   scripts/slurm.sh down [STATE_DIR]   stop the daemons `up` started, by their pid
#
# STATE_DIR (default ${TMPDIR:-/tmp}/esail-slurm) holds slurm.conf, the state, spool, pid and
# log files. Slurm's commands find the cluster through SLURM_CONF, which `up` prints:
#   export SLURM_CONF=STATE_DIR/slurm.conf
set -euo pipefail

cmd=${1:-}
state=${2:-${TMPDIR:-/tmp}/esail-slurm}

die() { echo "slurm.sh: $*" >&2; exit 2; }

# Stops one daemon by the pid in FILE, waiting up to 10 s for it to go.
stop_pid() {
    local file=$1 pid
    [ -s "$file" ] || return 0
    pid=$(cat "$file")
    if kill -0 "$pid" 2>/dev/null; then
        kill "$pid" || true
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$file"
}

# Waits up to 30 s for a daemon to write its pid file.
wait_pid() {
    local file=$1 name=$2 log=$3
    for _ in $(seq 300); do
        if [ -s "$file" ] && kill -0 "$(cat "$file")" 2>/dev/null; then return 0; fi
        sleep 0.1
    done
    echo "slurm.sh: $name did not start; its log ($log):" >&2
    tail -n 20 "$log" >&2 || true
    exit 1
}

up() {
    [ "$(id -u)" -eq 0 ] || die "needs root (SlurmUser=root, SlurmdUser=root)"
    for exe in munged slurmctld slurmd sinfo; do
        command -v "$exe" >/dev/null || die "$exe not found; apt-get install -y slurm-wlm munge"
    done
    mkdir -p "$state"/{ctld,spool,log}
    state=$(cd "$state" && pwd)

    # munge: slurm authenticates through the default socket, so use the system's daemon if
    # one answers, otherwise start one as the munge user.
    # Its own files go in /run/munge, which the munge user owns (STATE_DIR may be private).
    if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        mkdir -p /run/munge
        chown munge: /run/munge
        chmod 0755 /run/munge
        rm -f /run/munge/esail-munged.pid
        runuser -u munge -- munged --pid-file=/run/munge/esail-munged.pid \
            --log-file=/run/munge/esail-munged.log
        wait_pid /run/munge/esail-munged.pid munged /run/munge/esail-munged.log
        cp /run/munge/esail-munged.pid "$state/munged.pid"
    fi

    local host cpus
    host=$(hostname -s)
    cpus=$(nproc)
    cat > "$state/slurm.conf" <<CONF
# One-node cluster written by scripts/slurm.sh.
ClusterName=esail
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ReturnToService=2
MpiDefault=none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$state/slurm.conf"
    slurmctld -f "$SLURM_CONF"
    wait_pid "$state/slurmctld.pid" slurmctld "$state/log/slurmctld.log"
    slurmd -f "$SLURM_CONF"
    wait_pid "$state/slurmd.pid" slurmd "$state/log/slurmd.log"
    # The node registers within a few seconds.
    for _ in $(seq 300); do
        if sinfo -h -N -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then
            echo "slurm is up: export SLURM_CONF=$SLURM_CONF"
            return 0
        fi
        sleep 0.1
    done
    sinfo -N >&2 || true
    die "the node did not become idle; logs in $state/log"
}

down() {
    stop_pid "$state/slurmd.pid"
    stop_pid "$state/slurmctld.pid"
    stop_pid "$state/munged.pid"
    echo "slurm is down ($state)"
}

case $cmd in
    up) up ;;
    down) down ;;
    *) die "usage: scripts/slurm.sh up|down [STATE_DIR]" ;;
esac
