#!/usr/bin/env bash
# Starts or stops a single-node Slurm cluster on this machine, for gemfire's farm test and
# for trying the array-job template by hand (Debian 12, root, no systemd).
#
#   farm/slurm/cluster.sh start DIR   install Slurm and munge if missing, configure under DIR,
#                                     start munged, slurmctld and slurmd, wait until idle
#   farm/slurm/cluster.sh stop DIR    shut the cluster down and stop munged
#
# Clients must use the configuration: export SLURM_CONF=DIR/slurm.conf
set -euo pipefail

cmd=${1:?usage: cluster.sh start|stop DIR}
dir=$(mkdir -p "${2:?usage: cluster.sh start|stop DIR}" && cd "$2" && pwd)
export SLURM_CONF="$dir/slurm.conf"

install() {
    if command -v slurmctld >/dev/null && command -v munged >/dev/null; then
        return
    fi
    echo "installing slurm-wlm and munge from Debian" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
}

configure() {
    local host cpus
    host=$(hostname -s)
    cpus=$(nproc)
    mkdir -p "$dir/state" "$dir/spool" "$dir/log"
    cat >"$SLURM_CONF" <<CONF
ClusterName=gemfire
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerParameters=sched_interval=1
ReturnToService=2
KillWait=10
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=2000 State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
}

munge_ok() {
    timeout 5 munge -n 2>/dev/null | timeout 5 unmunge >/dev/null 2>&1
}

start() {
    install
    configure
    mkdir -p /run/munge /var/log/munge /var/lib/munge /etc/munge
    chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
    if [ ! -s /etc/munge/munge.key ]; then
        dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
        chown munge:munge /etc/munge/munge.key
        chmod 400 /etc/munge/munge.key
    fi
    if ! munge_ok; then
        # A munged that is shutting down (or hung) is replaced.
        pkill -x munged 2>/dev/null || true
        for _ in $(seq 50); do pgrep -x munged >/dev/null || break; sleep 0.1; done
        setpriv --reuid=munge --regid=munge --clear-groups /usr/sbin/munged -F \
            >"$dir/log/munged.log" 2>&1 &
        echo $! >"$dir/munged.pid"
        for _ in $(seq 100); do munge_ok && break; sleep 0.1; done
        munge_ok || { echo "munged did not start" >&2; cat "$dir/log/munged.log" >&2; return 1; }
    fi
    slurmctld -D -i >"$dir/log/slurmctld.out" 2>&1 &
    echo $! >"$dir/slurmctld.proc"
    slurmd -D >"$dir/log/slurmd.out" 2>&1 &
    echo $! >"$dir/slurmd.proc"
    for _ in $(seq 150); do
        state=$(timeout 5 sinfo -h -N -o %T 2>/dev/null | head -n1 || true)
        if [ "$state" = idle ]; then
            echo "slurm is up: node $(hostname -s) idle (SLURM_CONF=$SLURM_CONF)" >&2
            return 0
        fi
        sleep 0.2
    done
    echo "slurm did not become idle; last state: '${state:-none}'" >&2
    tail -n 20 "$dir"/log/*.log "$dir"/log/*.out >&2 || true
    return 1
}

stop() {
    timeout 10 scontrol shutdown >/dev/null 2>&1 || true
    for f in slurmctld.proc slurmd.proc; do
        if [ -f "$dir/$f" ]; then
            pid=$(cat "$dir/$f")
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
            rm -f "$dir/$f"
        fi
    done
    if [ -f "$dir/munged.pid" ]; then
        pid=$(cat "$dir/munged.pid")
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        rm -f "$dir/munged.pid"
    fi
    echo "slurm stopped" >&2
}

case "$cmd" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: cluster.sh start|stop DIR" >&2; exit 2 ;;
esac
