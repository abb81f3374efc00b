#!/usr/bin/env bash
# The Slurm path of docs/cluster.md, run for real on a single-node cluster from Debian's
# packages: the job script and the submit commands are extracted from the docs and run as they
# are. Checks: a Table 3 study as a job array with a dependent merge equals one unsharded run
# byte for byte; a stepped array likewise; a task cancelled mid-run is named by `dhis status`
# and the documented resubmission finishes it; an unsharded study inside an array task is
# complete.
#
# usage: tests/slurm/check_cluster.sh DHIS_BINARY WORK_DIR   (as root)
set -euo pipefail
# dhis output is captured before grep reads it: `dhis … | grep -q` races, since grep exits at
# its match and a later write of dhis then ends it by SIGPIPE (141), which pipefail reports.
repo="$(cd "$(dirname "$0")/../.." && pwd)"
dhis="$(realpath "$1")"
work="$(realpath -m "$2")"
state="$work/slurm-state"
w="$work/cluster"
rm -rf "$w"
mkdir -p "$w/runs"
start=$SECONDS

bash "$repo/.ci/slurm-up.sh" "$state"
trap 'bash "$repo/.ci/slurm-down.sh" "$state"' EXIT

say() { echo "check_cluster [$((SECONDS - start)) s]: $*"; }
fail() { echo "check_cluster: FAIL: $*" >&2; exit 1; }

# The job script and the submit commands, exactly as docs/cluster.md shows them.
block() { awk -v b="<!-- $1:begin -->" -v e="<!-- $1:end -->" '$0==b{on=1;next} $0==e{on=0} on' "$repo/docs/cluster.md" | sed '/^```/d'; }
block sbatch >"$w/study.sbatch"
block submit >"$w/submit.sh"
grep -q -- '--shard slurm' "$w/study.sbatch" || fail "no job script found in docs/cluster.md"
ln -s "$repo/studies" "$w/studies"
# The docs' script asks for 2 CPUs per task; on a smaller node that pends forever.
cpus=$(sinfo -h -o %c | head -1)
[ "$cpus" -ge 2 ] || sed -i "s/--cpus-per-task=2/--cpus-per-task=$cpus/" "$w/study.sbatch"
export PATH="$(dirname "$dhis"):$PATH"

# Waits until Slurm has no job left (this cluster runs only ours), at most $1 seconds.
drain() {
    local limit=$((SECONDS + $1))
    while [ -n "$(squeue -h -o %i 2>/dev/null)" ]; do
        [ "$SECONDS" -lt "$limit" ] || { squeue >&2; fail "jobs still queued after $1 s"; }
        sleep 0.5
    done
}

# 1. A job array and a dependent merge, as documented, against one unsharded run.
say "job array of table3_fine with a dependent merge"
(cd "$w" && bash submit.sh >/dev/null)
drain 120
dhis run "$repo/studies/table3_fine.toml" --out "$w/full" --quiet
for f in runs.parquet sensitivity.parquet sensitivity.md; do
    cmp "$w/full/$f" "$w/runs/table3_fine/$f" || fail "$f of the merged array differs from the unsharded run"
done
grep -q "assembled: complete" <<<"$(dhis status "$w/runs/table3_fine")" || fail "status of the merged folder"
say "array + merge: byte-identical to the unsharded run"

# 2. A stepped array: tasks 0, 2, 4, 6 are shards 1-4.
say "stepped array --array=0-6:2"
(cd "$w" && sbatch --parsable --array=0-6:2 --export=ALL,STUDY=studies/table3_fine.toml,OUT=runs/stepped study.sbatch >/dev/null)
drain 120
dhis merge "$w/runs/stepped" >/dev/null
cmp "$w/full/runs.parquet" "$w/runs/stepped/runs.parquet" || fail "stepped array differs"
say "stepped array: byte-identical"

# 3. Cancel one task mid-run; dhis status names it; the documented resubmission finishes it.
say "cancel a task mid-run"
cat >"$w/long.toml" <<'TOML'
name = "long"
analyses = ["handling"]
suspensions = ["S-III"]
[baseline]
"manoeuvre.duration_s" = 16.0
[design]
kind = "oat"
[[design.axis]]
name = "hydraulics.p0_mpa"
from = 0.5
to = 4.0
points = 4096
TOML
sed 's/--cpus-per-task=[0-9]*/--cpus-per-task=1/' "$w/study.sbatch" >"$w/one.sbatch"
job=$(cd "$w" && sbatch --parsable --array=0-1 --export=ALL,STUDY=long.toml,OUT=runs/long one.sbatch)
limit=$((SECONDS + 60))
until [ -e "$w/runs/long/parts/runs-000001.parquet" ]; do
    [ "$SECONDS" -lt "$limit" ] || fail "task 1 wrote no part within 60 s"
    sleep 0.2
done
scancel "${job}_1"
drain 120
state_1=$(scontrol show job "${job}_1" 2>/dev/null | grep -o 'JobState=[A-Z]*' | head -1 || true)
[ "$state_1" = "JobState=CANCELLED" ] || fail "task 1 is $state_1, expected CANCELLED"
grep -q "interrupted after" "$w"/slurm-"${job}"_1.out || fail "task 1 did not stop cleanly: $(cat "$w"/slurm-"${job}"_1.out)"
status=$(dhis status "$w/runs/long")
echo "$status"
echo "$status" | grep -q "shard 2/2 (array task 1)" || fail "dhis status does not name the cancelled task"
echo "$status" | grep -q "sbatch --array=1 JOB_SCRIPT" || fail "dhis status does not give the resubmission"
echo "$status" | grep -q "scontrol requeue ${job}_1" || fail "dhis status does not give the requeue"
grep -q '"missing_by_shard"' <<<"$(dhis status --format json "$w/runs/long")" || fail "json status"
(cd "$w" && sbatch --parsable --array=1 --export=ALL,STUDY=long.toml,OUT=runs/long one.sbatch >/dev/null)
drain 120
dhis merge "$w/runs/long" >/dev/null
dhis run "$w/long.toml" --out "$w/long-full" --quiet
cmp "$w/long-full/runs.parquet" "$w/runs/long/runs.parquet" || fail "the recovered study differs from one run"
say "cancelled task: named by dhis status, resubmitted alone, byte-identical after merge"

# 4. One unsharded study per array task: never sharded by the environment.
say "unsharded study inside an array task"
(cd "$w" && sbatch --parsable --array=0 --wrap "dhis run studies/fig07.toml --out runs/fig07 --quiet" >/dev/null)
drain 60
[ -e "$w/runs/fig07/runs.parquet" ] && [ ! -e "$w/runs/fig07/parts" ] || fail "fig07 inside an array task is not a complete unsharded run"
grep -q "assembled: complete" <<<"$(dhis status "$w/runs/fig07")" || fail "fig07 status"
say "all Slurm checks passed in $((SECONDS - start)) s"
