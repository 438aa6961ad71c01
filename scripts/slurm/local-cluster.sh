#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the real-scheduler test of sweeps
# (tests/slurm.rs, run by .ci/run). Needs root (it installs packages and runs the
# daemons as root).
#
#   scripts/slurm/local-cluster.sh start    # install where missing, configure, start, wait idle
#   scripts/slurm/local-cluster.sh status   # the daemons and `sinfo`
#   scripts/slurm/local-cluster.sh stop     # kill the daemons, whatever state they are in
#   scripts/slurm/local-cluster.sh env      # the `export SLURM_CONF=...` for sbatch, squeue, sinfo
#
# Everything it writes (slurm.conf, the munge key and socket, state, spool, logs, pid
# files) lives in one folder, FLEM_SLURM_DIR (default /tmp/flem-slurm), so it touches
# neither /etc/slurm nor a munged the machine already runs. The commands (sbatch,
# squeue, sinfo) find this cluster through SLURM_CONF=$FLEM_SLURM_DIR/slurm.conf.
# No systemd needed: the daemons are started directly, for containers.
set -euo pipefail

DIR=${FLEM_SLURM_DIR:-/tmp/flem-slurm}
CONF=$DIR/slurm.conf
SOCKET=$DIR/munge/munge.socket
# How long `start` waits for the node to be idle.
WAIT_S=${FLEM_SLURM_WAIT_S:-60}
# Not the default ports, so that a cluster the machine already runs is not in the way.
CTLD_PORT=${FLEM_SLURM_CTLD_PORT:-16817}
SLURMD_PORT=${FLEM_SLURM_SLURMD_PORT:-16818}

say() { echo "local-cluster: $*"; }
die() {
    echo "local-cluster: error: $*" >&2
    exit 1
}

# Debian's packages, installed with apt-get where a program is missing.
install_missing() {
    local need=()
    command -v munged >/dev/null || need+=(munge)
    command -v slurmctld >/dev/null || need+=(slurmctld)
    command -v slurmd >/dev/null || need+=(slurmd)
    command -v sbatch >/dev/null || need+=(slurm-client)
    [ ${#need[@]} -eq 0 ] && return
    command -v apt-get >/dev/null ||
        die "missing ${need[*]} and no apt-get: install slurm-wlm and munge by hand"
    [ "$(id -u)" -eq 0 ] || die "missing ${need[*]}: run as root to install them with apt-get"
    # slurm-wlm is the metapackage of slurmctld, slurmd and slurm-client.
    if [ ${#need[@]} -ge 3 ]; then need=(munge slurm-wlm); fi
    say "installing ${need[*]} with apt-get"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${need[@]}" >"$DIR/apt.log" 2>&1 || {
        tail -n 30 "$DIR/apt.log" >&2
        die "apt-get install ${need[*]} failed (log above, in full in $DIR/apt.log)"
    }
}

# The node as slurmd sees it (CPUs, sockets, cores, threads, memory): slurm.conf must not
# promise more, or slurmd refuses to register.
node_line() {
    local line
    line=$(slurmd -C | grep '^NodeName=') || die "slurmd -C did not describe this machine"
    # NodeName is the short host name, as SlurmctldHost.
    echo "$line" | sed "s/^NodeName=[^ ]*/NodeName=$(hostname -s)/"
}

write_conf() {
    mkdir -p "$DIR"/{state,spool,log}
    cat >"$CONF" <<EOF
# Written by scripts/slurm/local-cluster.sh: one node, this machine, no cgroups.
ClusterName=flem-local
SlurmctldHost=$(hostname -s)
SlurmUser=root
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
AuthType=auth/munge
AuthInfo=socket=$SOCKET
CredType=cred/munge
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
# Finished jobs stay visible to scontrol for a while (the test reads their exit codes).
MinJobAge=600
$(node_line) State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
}

start_munge() {
    if [ -S "$SOCKET" ] && pid_alive munged; then return; fi
    mkdir -p "$DIR/munge"
    # Others may reach the socket (sbatch as another user); the key itself is 0400.
    chmod 0755 "$DIR/munge"
    if [ ! -s "$DIR/munge/munge.key" ]; then
        # 1024 random bytes, as mungekey writes.
        dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1024 count=1 status=none
    fi
    chmod 0400 "$DIR/munge/munge.key"
    # --force: munged as root, and over a socket a killed munged left behind.
    munged --force --socket="$SOCKET" --key-file="$DIR/munge/munge.key" \
        --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" \
        --seed-file="$DIR/munge/munge.seed" ||
        fail "munged did not start"
}

# Whether the daemon NAME's pid file names a live process of that program.
pid_alive() {
    local pid
    pid=$(cat "$DIR/$1.pid" 2>/dev/null) || return 1
    [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ] &&
        ! grep -q '^State:.*zombie' "/proc/$pid/status" 2>/dev/null
}

show_logs() {
    for f in "$DIR"/log/*.log; do
        [ -f "$f" ] || continue
        echo "---- $f (last 40 lines)" >&2
        tail -n 40 "$f" >&2
    done
}

fail() {
    echo "local-cluster: error: $*" >&2
    show_logs
    stop
    exit 1
}

start() {
    mkdir -p "$DIR"
    install_missing
    stop >/dev/null
    # The logs of this start only: what `fail` prints.
    rm -f "$DIR"/log/*.log
    write_conf
    start_munge
    export SLURM_CONF=$CONF
    # Without -D they go to the background themselves and write their pid files.
    # -c: a clean start, without the jobs of an earlier one.
    slurmctld -c -f "$CONF" || fail "slurmctld did not start"
    slurmd -f "$CONF" || fail "slurmd did not start"
    local waited=0 state=""
    while :; do
        state=$(sinfo -h -N -o '%T' 2>/dev/null | head -n 1 || true)
        [ "$state" = idle ] && break
        if [ "$waited" -ge "$WAIT_S" ]; then
            fail "the node is not idle after ${WAIT_S} s (sinfo says: ${state:-nothing})"
        fi
        sleep 1
        waited=$((waited + 1))
    done
    say "node $(hostname -s) idle after ${waited} s; use it with"
    say "  export SLURM_CONF=$CONF"
}

# Kills our daemons (from their pid files, then by their config file for those whose
# pid file is gone), TERM first and KILL after 5 s. Never fails.
stop() {
    local pids=() pid name
    # Jobs first, while slurmctld can still end them.
    if pid_alive slurmctld; then
        SLURM_CONF=$CONF timeout 5 scancel --user="$(id -un)" 2>/dev/null || true
    fi
    for name in slurmd slurmctld munged; do
        pid=$(cat "$DIR/$name.pid" 2>/dev/null || true)
        if [ -n "$pid" ] && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ]; then
            pids+=("$pid")
        fi
    done
    # A daemon that lost its pid file (killed while starting): found by our folder on its
    # command line, so nothing else is touched.
    for pid in $(pgrep -f -- "$DIR/" 2>/dev/null || true); do
        case "$(cat "/proc/$pid/comm" 2>/dev/null)" in
        slurmd | slurmctld | munged | slurmstepd) pids+=("$pid") ;;
        esac
    done
    if [ ${#pids[@]} -gt 0 ]; then
        mapfile -t pids < <(printf '%s\n' "${pids[@]}" | sort -u)
        kill -TERM "${pids[@]}" 2>/dev/null || true
        for _ in $(seq 50); do
            local alive=0
            for pid in "${pids[@]}"; do
                kill -0 "$pid" 2>/dev/null && alive=1
            done
            [ $alive -eq 0 ] && break
            sleep 0.1
        done
        kill -KILL "${pids[@]}" 2>/dev/null || true
    fi
    rm -f "$DIR"/{slurmd,slurmctld,munged}.pid "$SOCKET"
    say "stopped (${#pids[@]} processes)"
}

status() {
    local name
    for name in munged slurmctld slurmd; do
        if pid_alive "$name"; then
            say "$name running (pid $(cat "$DIR/$name.pid"))"
        else
            say "$name not running"
        fi
    done
    if [ -f "$CONF" ]; then
        SLURM_CONF=$CONF sinfo 2>&1 || true
    fi
}

case "${1:-}" in
start) start ;;
stop) stop ;;
status) status ;;
env) echo "export SLURM_CONF=$CONF" ;;
*)
    echo "usage: $0 start|stop|status|env" >&2
    exit 2
    ;;
esac
