#!/usr/bin/env bash
# Bring up a real single-node Slurm cluster (Debian's slurmctld/slurmd/munge packages) for the
# tests, as root, on a machine without systemd: munged, slurmctld and slurmd run as plain
# background processes whose PIDs go into the state dir, for .ci/slurm-down.sh to stop.
#
#   bash .ci/slurm-up.sh [STATE_DIR]      (default /tmp/dhis-slurm)
#
# Returns once `sinfo` shows the node idle; the cluster's one partition, `debug`, is the
# default. Its logs and spool directories live under STATE_DIR; the config is written to
# /etc/slurm/slurm.conf (where the Slurm commands look by default) and copied to STATE_DIR.
# No accounting (so no sacct): callers poll squeue / scontrol show job.
set -euo pipefail

state="${1:-/tmp/dhis-slurm}"
timeout_s=60
here="$(cd "$(dirname "$0")" && pwd)"

case "$state" in
    /*) ;;
    *) state="$(pwd)/$state" ;;
esac
# slurm.conf has no quoting for paths.
if [[ "$state" =~ [[:space:]#=] ]]; then
    echo "slurm-up: state dir must not contain spaces, '#' or '=': $state" >&2
    exit 2
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "slurm-up: must run as root" >&2
    exit 2
fi

log() { echo "slurm-up: $*" >&2; }

# --- Packages -------------------------------------------------------------------------------
pkgs=(slurmctld slurmd slurm-client munge)
missing=()
for p in "${pkgs[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$p")
    fi
done
if [ "${#missing[@]}" -gt 0 ]; then
    mkdir -p "$state"
    log "installing ${missing[*]}"
    # Keep the packages' maintainer scripts from starting daemons with their default config
    # (invoke-rc.d honours policy-rc.d exit 101); only if the machine has no policy of its own.
    made_policy=0
    if [ ! -e /usr/sbin/policy-rc.d ]; then
        trap 'rm -f /usr/sbin/policy-rc.d' EXIT
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
        chmod 0755 /usr/sbin/policy-rc.d
        made_policy=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt_install() { apt-get install -y -q --no-install-recommends "${pkgs[@]}" >>"$state/apt.log" 2>&1; }
    # The package lists may be missing or stale on a fresh machine: update only if needed.
    status=0
    apt_install || { log "apt-get install failed; running apt-get update and retrying";
                     { apt-get update -q >>"$state/apt.log" 2>&1 && apt_install; } || status=$?; }
    if [ "$made_policy" -eq 1 ]; then rm -f /usr/sbin/policy-rc.d; trap - EXIT; fi
    if [ "$status" -ne 0 ]; then
        tail -n 40 "$state/apt.log" >&2
        log "could not install ${pkgs[*]}"
        exit 1
    fi
fi

# --- A previous cluster from this state dir -------------------------------------------------
# Stop it (a no-op after slurm-down.sh), then start from empty state: job ids restart at 1.
bash "$here/slurm-down.sh" "$state"
mkdir -p "$state"
rm -rf "$state/ctld" "$state/slurmd" "$state/run"
rm -f "$state"/{munged,slurmctld,slurmd}.{pid,log,out} "$state/slurm.conf"
mkdir -p "$state/ctld" "$state/slurmd" "$state/run"

# --- munge ----------------------------------------------------------------------------------
# /run/munge is normally made by systemd-tmpfiles; munged must run as user munge and
# refuses a key that is not private to it.
install -d -o munge -g munge -m 0755 /run/munge
install -d -o munge -g munge -m 0700 /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0700 /etc/munge
if [ ! -s /etc/munge/munge.key ]; then
    if command -v mungekey >/dev/null; then
        mungekey --create --keyfile=/etc/munge/munge.key --force
    else
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
    fi
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key

munge_ok() { munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; }

# PID of a background daemon, once it has exec'd into the expected program (checked by
# slurm-down.sh via /proc/PID/comm, so a recycled PID is never signalled).
record_pid() { echo "$2" >"$state/$1.pid"; }

# On failure: each daemon's log file, or its stderr if the log is empty (slurm's -D writes
# every log line to both; only errors from before the log is open are in stderr alone).
dump_logs() {
    local d f
    for d in munged slurmctld slurmd; do
        f="$state/$d.log"
        [ -s "$f" ] || f="$state/$d.out"
        [ -s "$f" ] || continue
        echo "----- $f (last 40 lines) -----" >&2
        tail -n 40 "$f" >&2
    done
}

fail() {
    log "$*"
    dump_logs
    bash "$here/slurm-down.sh" "$state" || true
    exit 1
}

# A munged that is already answering (not started by us, e.g. by an init script) is used as
# is and not recorded, so slurm-down.sh leaves it alone.
if munge_ok; then
    log "munged already running; using it"
else
    # Remove a stale socket left by a munged that was killed.
    rm -f /run/munge/munge.socket.2 /run/munge/munge.socket.2.lock
    setpriv --reuid=munge --regid=munge --init-groups \
        /usr/sbin/munged --foreground </dev/null >>"$state/munged.out" 2>&1 &
    record_pid munged $!
    for _ in $(seq 1 50); do
        munge_ok && break
        kill -0 "$(cat "$state/munged.pid")" 2>/dev/null || fail "munged exited"
        sleep 0.2
    done
    munge_ok || fail "munged does not answer"
fi

# --- slurm.conf -----------------------------------------------------------------------------
host="$(hostname -s)"
# The node's real shape (CPUs, sockets, cores, threads, memory) as slurmd sees it, so the
# node registers without being drained for "low socket*core*thread count" or memory.
shape="$(slurmd -C 2>/dev/null | sed -n 1p | tr ' ' '\n' |
         grep -E '^(CPUs|Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore|RealMemory)=' |
         tr '\n' ' ')" || true
case "$shape" in
    *CPUs=*RealMemory=*) ;;
    *) shape="CPUs=$(nproc) " ;;
esac
truebin="$(type -P true)"  # a path, not the shell builtin

mkdir -p /etc/slurm
cat >"$state/slurm.conf" <<EOF
# Written by .ci/slurm-up.sh: a single-node test cluster, no cgroups, no accounting.
ClusterName=dhis
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
# Credential lifetime; also how long a requeued job waits before it may start again
# (default 120 s; slurm's minimum is 5).
AuthInfo=cred_expire=10
CredType=cred/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/slurmd
SlurmctldPidFile=$state/run/slurmctld.pid
SlurmdPidFile=$state/run/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
MailProg=$truebin
# No cgroups here: track processes by parent PID, no binding, no accounting.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
# Responsive for tests: schedule every second; on scancel SIGKILL follows SIGTERM after
# KillWait (slurmd waits at least 5 s regardless); keep finished jobs' records for MinJobAge s
# (scontrol show job / squeue -t all / requeue need them; plain squeue drops them at once).
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1,bf_interval=1
MessageTimeout=10
KillWait=2
InactiveLimit=0
MinJobAge=300
Waittime=0
SlurmdTimeout=30
SlurmctldTimeout=30
ReturnToService=2
JobRequeue=1
NodeName=$host NodeAddr=127.0.0.1 ${shape}State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
cp "$state/slurm.conf" /etc/slurm/slurm.conf

# --- slurmctld, then slurmd -----------------------------------------------------------------
start=$SECONDS
/usr/sbin/slurmctld -D </dev/null >>"$state/slurmctld.out" 2>&1 &
record_pid slurmctld $!
until timeout 5 scontrol ping 2>/dev/null | grep -q 'is UP'; do
    kill -0 "$(cat "$state/slurmctld.pid")" 2>/dev/null || fail "slurmctld exited"
    [ $((SECONDS - start)) -lt "$timeout_s" ] || fail "slurmctld not up after ${timeout_s}s"
    sleep 0.2
done

/usr/sbin/slurmd -D </dev/null >>"$state/slurmd.out" 2>&1 &
record_pid slurmd $!
until [ "$(timeout 5 sinfo -h -n "$host" -o %T 2>/dev/null)" = idle ]; do
    kill -0 "$(cat "$state/slurmd.pid")" 2>/dev/null || fail "slurmd exited"
    kill -0 "$(cat "$state/slurmctld.pid")" 2>/dev/null || fail "slurmctld exited"
    if [ $((SECONDS - start)) -ge "$timeout_s" ]; then
        sinfo -N -l >&2 || true
        fail "node $host not idle after ${timeout_s}s"
    fi
    sleep 0.2
done
log "node $host idle after $((SECONDS - start))s (state in $state)"
