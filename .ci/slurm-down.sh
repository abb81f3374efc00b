#!/usr/bin/env bash
# Tear down the cluster that .ci/slurm-up.sh started from the same state dir: cancel its jobs,
# then stop slurmd, slurmctld and munged by the PIDs recorded there, and wait for them to
# exit. Never fails the caller: daemons already gone, or no state dir at all, are fine.
#
#   bash .ci/slurm-down.sh [STATE_DIR]    (default /tmp/dhis-slurm)
set -euo pipefail

state="${1:-/tmp/dhis-slurm}"
[ -d "$state" ] || exit 0

# PID recorded for daemon $1, if that process is still alive and still that program (a
# recycled PID is never signalled). A zombie counts as gone: it holds no ports or files, and
# PID 1 on these machines may take seconds to reap it. Alive = some thread not a zombie.
live_pid() {
    local f="$state/$1.pid" pid t st
    [ -s "$f" ] || return 1
    pid="$(cat "$f" 2>/dev/null)" || return 1
    [[ "$pid" =~ ^[0-9]+$ ]] || return 1
    [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$1" ] || return 1
    for t in /proc/"$pid"/task/*; do
        st="$(sed -E 's/^[0-9]+ \(.*\) (.).*/\1/' "$t/stat" 2>/dev/null)" || continue
        if [ -n "$st" ] && [ "$st" != Z ]; then
            echo "$pid"
            return 0
        fi
    done
    return 1
}

# Jobs first, while slurmctld and slurmd still run, so no job's processes (slurmstepd and the
# job's own) outlive the cluster.
if live_pid slurmctld >/dev/null; then
    jobs="$(timeout 10 squeue -h -o %i 2>/dev/null || true)"
    if [ -n "$jobs" ]; then
        # shellcheck disable=SC2086
        timeout 10 scancel $jobs 2>/dev/null || true
        for _ in $(seq 1 50); do
            [ -z "$(timeout 5 squeue -h -o %i 2>/dev/null || true)" ] && break
            sleep 0.2
        done
    fi
fi

# SIGTERM, up to 15 s to exit, then SIGKILL.
stop() {
    local name="$1" pid
    pid="$(live_pid "$name")" || { rm -f "$state/$name.pid"; return 0; }
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 75); do
        live_pid "$name" >/dev/null || break
        sleep 0.2
    done
    if live_pid "$name" >/dev/null; then
        echo "slurm-down: $name ($pid) ignored SIGTERM; killing it" >&2
        kill -KILL "$pid" 2>/dev/null || true
        for _ in $(seq 1 25); do
            live_pid "$name" >/dev/null || break
            sleep 0.2
        done
    fi
    rm -f "$state/$name.pid"
}

stop slurmd
stop slurmctld
stop munged
exit 0
