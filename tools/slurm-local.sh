#!/usr/bin/env bash
# A one-node SLURM cluster on this Debian machine, for running the pipeline through
# workflow/profiles/slurm without a real cluster (CI, trying the profile on a workstation).
#
#   sudo tools/slurm-local.sh start    # installs slurmctld slurmd slurm-client munge if missing, starts them
#   tools/slurm-local.sh status        # exit 0 when the node is up; prints its pids and `sinfo`
#   sudo tools/slurm-local.sh stop     # cancels its jobs and stops exactly the daemons it started
#
# The node is this machine (`hostname -s`) with all its CPUs, 90% of its memory and one `gpu` gres backed by
# /dev/null (so jobs that ask --gpus=1 are accepted; no GPU is used), served by two partitions, `cpu`
# (default) and `gpu`. No accounting database: `sacct` does not work, so the profile polls with `squeue`
# and the cluster keeps finished jobs visible to squeue for an hour (MinJobAge=3600). EnforcePartLimits=ALL
# makes a job that asks more CPUs or memory than the node has fail at submission instead of pending forever.
# Every file it writes (slurm.conf, gres.conf, pid files, logs, spool and state) lives in the state folder,
# AFA_SLURM_STATE (default: .slurm-local/ in the repository, gitignored), and /etc/slurm/slurm.conf is a
# symbolic link to its slurm.conf: the client commands inside a job find the cluster only there (the
# SLURM executor plugin removes SLURM_* variables, SLURM_CONF included, before it calls srun in a job).
# An /etc/slurm/slurm.conf that is not that link is never touched: start stops with an error instead.
# Slurm 22.05 (Debian 12) checked.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
STATE="${AFA_SLURM_STATE:-$ROOT/.slurm-local}"
CONF="$STATE/slurm.conf"
ETC_CONF=/etc/slurm/slurm.conf
NODE="$(hostname -s)"
MUNGE_SOCKET=/run/munge/munge.socket.2
PACKAGES=(slurmctld slurmd slurm-client munge)

log() { echo "slurm-local: $*" >&2; }
die() {
    log "error: $*"
    exit 1
}

alive() { # alive PIDFILE: the process recorded in PIDFILE runs
    [[ -s "$1" ]] && kill -0 "$(cat "$1")" 2>/dev/null
}

install_packages() {
    local missing=()
    for bin in slurmctld slurmd sbatch munged; do
        command -v "$bin" >/dev/null || missing+=("$bin")
    done
    ((${#missing[@]} == 0)) && return 0
    [[ $EUID -eq 0 ]] || die "missing ${missing[*]}; run as root to install ${PACKAGES[*]} (apt-get)"
    command -v apt-get >/dev/null || die "missing ${missing[*]} and no apt-get: install ${PACKAGES[*]} yourself"
    log "installing ${PACKAGES[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${PACKAGES[@]}" >/dev/null
}

write_conf() {
    local cpus mem user
    cpus="$(nproc)"
    mem="$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)"
    user="$(id -un)"
    mkdir -p "$STATE/ctld" "$STATE/spool" "$STATE/log"
    cat >"$STATE/gres.conf.tmp" <<EOF
# one "gpu" gres so jobs asking --gpus=1 run; File= is required (a file-less gpu gres makes the node INVAL)
NodeName=$NODE Name=gpu File=/dev/null
EOF
    mv "$STATE/gres.conf.tmp" "$STATE/gres.conf"
    cat >"$CONF.tmp" <<EOF
# Written by tools/slurm-local.sh: a one-node cluster on $NODE, no accounting.
ClusterName=afa-local
SlurmctldHost=$NODE
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
GresTypes=gpu
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# squeue is the status command without accounting: keep finished jobs visible long enough
MinJobAge=3600
EnforcePartLimits=ALL
DefMemPerCPU=1000
ReturnToService=2
KillWait=5
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
NodeName=$NODE CPUs=$cpus RealMemory=$mem Gres=gpu:1 State=UNKNOWN
PartitionName=cpu Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
PartitionName=gpu Nodes=$NODE MaxTime=INFINITE State=UP
EOF
    mv "$CONF.tmp" "$CONF"
}

link_conf() {
    if [[ -L $ETC_CONF && "$(readlink "$ETC_CONF")" == "$CONF" ]]; then
        return 0
    fi
    if [[ -e $ETC_CONF || -L $ETC_CONF ]]; then
        die "$ETC_CONF exists and is not this cluster's (a link to $CONF): this machine has a SLURM setup of its own; use that, or move $ETC_CONF away"
    fi
    mkdir -p "$(dirname "$ETC_CONF")"
    ln -s "$CONF" "$ETC_CONF"
}

start_munge() {
    if [[ -S $MUNGE_SOCKET ]] && munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        return 0 # a munged runs already (ours or the system's): use it
    fi
    [[ -s /etc/munge/munge.key ]] || die "no /etc/munge/munge.key: reinstall munge (apt-get install --reinstall munge)"
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    local as=()
    if [[ $EUID -eq 0 ]] && id munge >/dev/null 2>&1; then
        chown munge:munge /run/munge /var/log/munge /var/lib/munge
        as=(runuser -u munge --)
    fi
    # munged forks; its pid file is written by the daemon itself
    "${as[@]}" munged --pid-file=/run/munge/munged.pid
    for _ in $(seq 50); do
        if munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && [[ -s /run/munge/munged.pid ]]; then
            cp /run/munge/munged.pid "$STATE/munged.pid"
            return 0
        fi
        sleep 0.1
    done
    die "munged did not answer on $MUNGE_SOCKET (see /var/log/munge/munged.log)"
}

node_state() {
    SLURM_CONF="$CONF" sinfo -h -n "$NODE" -o %T 2>/dev/null | head -1
}

cmd_start() {
    install_packages
    mkdir -p "$STATE"
    if alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid"; then
        log "already running (slurmctld $(cat "$STATE/slurmctld.pid"), slurmd $(cat "$STATE/slurmd.pid"))"
        return 0
    fi
    write_conf
    link_conf
    start_munge
    export SLURM_CONF="$CONF"
    alive "$STATE/slurmctld.pid" || slurmctld -f "$CONF"
    alive "$STATE/slurmd.pid" || slurmd -f "$CONF"
    local state=""
    for _ in $(seq 100); do
        state="$(node_state)"
        case "$state" in
        idle* | mixed* | allocated*) break ;;
        esac
        sleep 0.2
    done
    case "$state" in
    idle* | mixed* | allocated*) ;;
    *) die "node $NODE is '${state:-unreachable}' (logs: $STATE/log/)" ;;
    esac
    SLURM_CONF="$CONF" sinfo >&2
    log "up ($ETC_CONF -> $CONF)"
}

cmd_stop() {
    export SLURM_CONF="$CONF"
    if alive "$STATE/slurmctld.pid"; then
        scancel --full --quiet --user "$(id -un)" 2>/dev/null || true
    fi
    local name pidfile pid
    for name in slurmd slurmctld munged; do
        pidfile="$STATE/$name.pid"
        [[ -e $pidfile ]] || continue
        if alive "$pidfile"; then
            pid="$(cat "$pidfile")"
            kill "$pid"
            for _ in $(seq 50); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            kill -0 "$pid" 2>/dev/null && kill -9 "$pid"
            log "stopped $name ($pid)"
        fi
        rm -f "$pidfile"
    done
    if [[ -L $ETC_CONF && "$(readlink "$ETC_CONF")" == "$CONF" ]]; then
        rm -f "$ETC_CONF"
    fi
}

cmd_status() {
    local up=0 name
    for name in slurmctld slurmd munged; do
        if alive "$STATE/$name.pid"; then
            log "$name running ($(cat "$STATE/$name.pid"))"
        elif [[ $name != munged ]]; then
            log "$name not running"
            up=3
        fi
    done
    if ((up == 0)); then
        SLURM_CONF="$CONF" sinfo >&2
    fi
    return $up
}

case "${1:-}" in
start) cmd_start ;;
stop) cmd_stop ;;
status) cmd_status ;;
*)
    echo "usage: $0 start|stop|status   (state folder: $STATE)" >&2
    exit 2
    ;;
esac
