#!/bin/bash
# Starts (or stops) a one-node Slurm cluster on localhost, everything under DIR: munged with
# its own socket, slurmctld and slurmd with a configuration written here. For calib's Slurm
# test (tests/it/slurm.rs) and for trying `calib sweep --emit slurm` on a laptop.
#
#   scripts/slurm/local-cluster.sh start DIR [CPUS]   prints the SLURM_CONF to export
#   scripts/slurm/local-cluster.sh stop DIR
#
# Needs Debian's slurm-wlm and munge (`apt-get install slurm-wlm munge`) and root (the daemons
# run as the invoking user).
set -euo pipefail
cmd=${1:?start|stop}
dir=$(realpath -m "${2:?DIR}")
cpus=${3:-$(nproc)}
conf="$dir/slurm.conf"
case "$cmd" in
start)
    mkdir -p "$dir"/{state,spool,log,munge}
    chmod 700 "$dir/munge"
    key=/etc/munge/munge.key
    if [ ! -r "$key" ]; then
        key="$dir/munge/munge.key"
        dd if=/dev/urandom bs=1 count=1024 of="$key" 2>/dev/null
        chmod 400 "$key"
    fi
    munged --socket="$dir/munge/munge.socket" --key-file="$key" \
        --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munge.seed" --force
    user=$(id -un)
    # free ports: the test may run beside a real cluster
    port=$(( 20000 + RANDOM % 20000 ))
    cat > "$conf" <<CONF
ClusterName=calib-local
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
SlurmctldPort=$port
SlurmdPort=$((port + 1))
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SlurmdTimeout=30
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld -f "$conf"
    slurmd -f "$conf" -N localhost
    for _ in $(seq 1 60); do
        if SLURM_CONF="$conf" sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            echo "$conf"
            exit 0
        fi
        sleep 0.5
    done
    echo "slurm did not come up; logs in $dir/log" >&2
    exit 1
    ;;
stop)
    for p in slurmd slurmctld; do
        [ -f "$dir/$p.pid" ] && kill "$(cat "$dir/$p.pid")" 2>/dev/null || true
    done
    [ -f "$dir/munge/munged.pid" ] && kill "$(cat "$dir/munge/munged.pid")" 2>/dev/null || true
    ;;
*)
    echo "usage: $0 start|stop DIR [CPUS]" >&2
    exit 2
    ;;
esac
