#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for tests/experiments.rs's
# `slurm_runs_the_emitted_array_and_merge_like_a_local_sweep` (the emitted
# `--emit slurm` job array plus its merge, against a local sweep).
#
#   tools/slurm_single_node.sh start   install (Debian's slurm-wlm + munge),
#                                      configure, start; prints `ready`
#   tools/slurm_single_node.sh stop    cancel jobs, stop what `start` started
#
# Needs root and apt (Debian 12). No systemd: the daemons are started by hand.
# Under gVisor and in containers only the plain plugins work: process
# tracking by /proc, no task binding, no cgroups, no accounting. `start` is
# idempotent: it installs, writes and starts only what is missing.
set -euo pipefail

STATE=/var/lib/shoal-slurm
CONF=/etc/slurm/slurm.conf
NODE=$(hostname -s)

say() { echo "slurm_single_node: $*" >&2; }

# running NAME: a daemon we started is alive (its PID file, checked against
# the process name so that a reused PID does not count).
running() {
    local f=$STATE/$1.pid
    [[ -s $f ]] && [[ "$(cat "/proc/$(cat "$f")/comm" 2>/dev/null)" == "$1" ]]
}

install() {
    command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
        && command -v munged >/dev/null && command -v sbatch >/dev/null && return
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >&2
    apt-get install -y -q --no-install-recommends slurm-wlm slurm-client munge >&2
}

configure() {
    mkdir -p /etc/slurm "$STATE/ctld" "$STATE/d" /var/log/slurm /run/slurm
    chown slurm:slurm "$STATE/ctld" /var/log/slurm /run/slurm
    # A small RealMemory, so that a test's --mem request is what is checked.
    cat >"$CONF.new" <<EOF
ClusterName=shoaltest
SlurmctldHost=$NODE
SlurmUser=slurm
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
InactiveLimit=0
MinJobAge=600
KillWait=10
Waittime=0
NodeName=$NODE CPUs=$(nproc) RealMemory=1024 State=UNKNOWN
PartitionName=main Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
    if cmp -s "$CONF.new" "$CONF"; then rm "$CONF.new"; else mv "$CONF.new" "$CONF"; fi
}

start_munge() {
    running munged && return
    if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        say "a munged is already running; using it"
        return
    fi
    if [[ ! -s /etc/munge/munge.key ]]; then
        mungekey --create --force
        chown munge:munge /etc/munge/munge.key
        chmod 0400 /etc/munge/munge.key
    fi
    mkdir -p /run/munge /var/log/munge /var/lib/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge
    rm -f /run/munge/munged.pid
    runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 50); do [[ -s /run/munge/munged.pid ]] && break; sleep 0.1; done
    cp /run/munge/munged.pid "$STATE/munged.pid"
}

# start NAME: slurmctld or slurmd (each forks into the background and
# writes its PID file under /run/slurm).
start() {
    running "$1" && return
    rm -f "/run/slurm/$1.pid"
    "/usr/sbin/$1" || true
    for _ in $(seq 100); do [[ -s /run/slurm/$1.pid ]] && break; sleep 0.1; done
    if [[ ! -s /run/slurm/$1.pid ]]; then
        say "$1 did not start:"
        tail -20 "/var/log/slurm/$1.log" >&2 || true
        exit 1
    fi
    cp "/run/slurm/$1.pid" "$STATE/$1.pid"
}

wait_idle() {
    local s=""
    for _ in $(seq 60); do
        s=$(sinfo -h -n "$NODE" -o %T 2>/dev/null || true)
        case $s in
            idle*|mixed*|allocated*) echo ready; return ;;
            down*|drain*|unknown*) scontrol update NodeName="$NODE" State=RESUME 2>/dev/null || true ;;
        esac
        sleep 1
    done
    say "the node is not idle after 60 s (state: ${s:-none})"
    exit 1
}

stop() {
    if running slurmctld; then
        scancel --full --quiet $(squeue -h -o %i 2>/dev/null) 2>/dev/null || true
    fi
    local n
    for n in slurmd slurmctld munged; do
        if running "$n"; then
            kill "$(cat "$STATE/$n.pid")" || true
            say "stopped $n"
        fi
        rm -f "$STATE/$n.pid"
    done
}

case ${1:-start} in
    start) install; configure; start_munge; start slurmctld; start slurmd; wait_idle ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
