#!/usr/bin/env bash
# Runs a sweep as a Slurm job array on a one-node Slurm started on this machine and checks that
# the merged result is the unsharded one: installs Debian's slurm-wlm and munge if missing,
# starts munged, slurmctld and slurmd directly (no systemd; the node is this machine with 2 CPUs,
# no accounting; configuration, state, spool and logs in a temporary folder), submits
# docs/cluster/sweep.sbatch as an array and the dependent sweep-merge job as
# docs/cluster/README.md shows, waits for both, runs the same sweep locally unsharded and compares
# the two runs.csv row for row (same header, same rows in id order, numbers as text). Prints the
# rows compared and the wall times of the Slurm and the local run. The daemons are stopped and
# the temporary folder removed on exit, also on failure.
#
#   tools/scripts/slurm-sweep.sh [SWEEP.toml [OUT]]
#
# SWEEP defaults to sweeps/robustness.toml, OUT to target/slurm/<sweep's stem>; OUT gets part-*,
# merged/, local/ and logs/ (the tasks' logs). Environment: PRNN_COSIM (the binary, default
# target/release/prnn-cosim; its folder goes first on the jobs' PATH), FMU (default
# target/fmu/PrnnAbc.fmu), ARRAY (the --array range, default 0-7), CPUS_PER_TASK (default 1, at
# most 2: sweep.sbatch asks 8, which a 2-CPU node never schedules), TIMEOUT (seconds to wait for
# the jobs, default 1800). Needs root or sudo for apt-get and the daemons, and the Slurm ports
# 6817 and 6818 free.
set -euo pipefail

# Paths on the command line and in the environment are relative to the caller's folder.
abspath() { case "$1" in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }
root=$(cd "$(dirname "$0")/../.." && pwd)
SWEEP=$(abspath "${1:-$root/sweeps/robustness.toml}")
stem=$(basename "$SWEEP" .toml)
OUT=$(abspath "${2:-$root/target/slurm/$stem}")
PRNN_COSIM=$(abspath "${PRNN_COSIM:-$root/target/release/prnn-cosim}")
FMU=$(abspath "${FMU:-$root/target/fmu/PrnnAbc.fmu}")
ARRAY=${ARRAY:-0-7}
CPUS_PER_TASK=${CPUS_PER_TASK:-1}
TIMEOUT=${TIMEOUT:-1800}
NODE_CPUS=2
cd "$root"

[ -f "$SWEEP" ] || { echo "no sweep file $SWEEP" >&2; exit 1; }
[ -x "$PRNN_COSIM" ] || { echo "no prnn-cosim at $PRNN_COSIM (cargo build --release)" >&2; exit 1; }
[ -f "$FMU" ] || { echo "no FMU at $FMU (cargo xtask fmu)" >&2; exit 1; }
case "$CPUS_PER_TASK" in
    [1-9]) [ "$CPUS_PER_TASK" -le "$NODE_CPUS" ] ||
        { echo "CPUS_PER_TASK=$CPUS_PER_TASK: the node has $NODE_CPUS" >&2; exit 1; } ;;
    *) echo "CPUS_PER_TASK=$CPUS_PER_TASK: need 1 to $NODE_CPUS" >&2; exit 1 ;;
esac
for port in 6817 6818; do
    if (exec 3<>"/dev/tcp/127.0.0.1/$port") 2>/dev/null; then
        echo "port $port is in use (another Slurm running?)" >&2
        exit 1
    fi
done
case "$PRNN_COSIM$OUT$FMU$SWEEP" in
    *[[:space:],]*) echo "paths with spaces or commas are not supported" >&2; exit 1 ;;
esac

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
missing=()
for p in slurm-wlm munge; do
    dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "== apt-get install ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
        "${missing[@]}"
fi

# The daemons' files. munged runs as the munge user and checks that its socket's folder is
# searchable by everyone, so the temporary folder is 0755.
tmp=$(mktemp -d "${TMPDIR:-/tmp}/slurm-sweep.XXXXXX")
chmod 0755 "$tmp"
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/log"
$sudo install -d -o munge -g munge -m 0711 "$tmp/munge"
socket=$tmp/munge/munge.socket
export SLURM_CONF=$tmp/slurm.conf
array_id="" merge_id=""

# Stops what this script started: its jobs, slurmd, slurmctld, munged (by their pid files), then
# removes the temporary folder. Runs after the Slurm part and again on exit.
pid_of() { [ -s "$1" ] && cat "$1" 2>/dev/null || true; }
# Whether a process runs (an exited daemon stays a zombie until init reaps it).
alive() { local s; s=$(ps -o stat= -p "$1" 2>/dev/null) && [ "${s:0:1}" != Z ]; }
stop_pid() {
    local pid=$1 i
    [ -n "$pid" ] && [ -d "/proc/$pid" ] || return 0
    $sudo kill "$pid" 2>/dev/null || true
    for i in $(seq 100); do
        alive "$pid" || break
        sleep 0.1
    done
    ! alive "$pid" || $sudo kill -9 "$pid" 2>/dev/null || true
    # Until init has reaped it, so that no Slurm process is listed afterwards.
    for i in $(seq 50); do
        [ -d "/proc/$pid" ] || return 0
        sleep 0.1
    done
}
stop_slurm() {
    [ -d "$tmp" ] || return 0
    local ids pids i
    ids=$(echo "$array_id $merge_id" | xargs)
    if [ -n "$ids" ] && [ -n "$(pid_of "$tmp/slurmctld.pid")" ]; then
        # The array tasks' own job ids too: their steps are named by them.
        ids=$(echo "$ids $(squeue -h -o %A -j "${ids// /,}" 2>/dev/null)" | xargs)
        scancel ${ids} 2>/dev/null || true
        for i in $(seq 50); do
            [ -z "$(squeue -h -j "${ids// /,}" 2>/dev/null)" ] && break
            sleep 0.2
        done
        # Job steps of these jobs that outlived a cancel.
        pids=$(pgrep -f "^slurmstepd: \[(${ids// /|})[._]" || true)
        [ -z "$pids" ] || $sudo kill -9 $pids 2>/dev/null || true
    fi
    stop_pid "$(pid_of "$tmp/slurmd.pid")"
    stop_pid "$(pid_of "$tmp/slurmctld.pid")"
    stop_pid "$(pid_of "$tmp/munge/munged.pid")"
    $sudo rm -rf "$tmp"
}
trap stop_slurm EXIT
trap 'exit 130' INT TERM HUP

elapsed() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }
fail() {
    echo "FAILED: $*" >&2
    for f in "$tmp/log/slurmctld.log" "$tmp/log/slurmd.log"; do
        [ -f "$f" ] && { echo "--- last lines of $(basename "$f")" >&2; tail -n 20 "$f" >&2; }
    done
    exit 1
}

if [ ! -f /etc/munge/munge.key ]; then
    $sudo mungekey --create --keyfile=/etc/munge/munge.key
    $sudo chown munge:munge /etc/munge/munge.key
    $sudo chmod 0600 /etc/munge/munge.key
fi
$sudo runuser -u munge -- munged --socket="$socket" --key-file=/etc/munge/munge.key \
    --log-file="$tmp/munge/munged.log" --pid-file="$tmp/munge/munged.pid" \
    --seed-file="$tmp/munge/munged.seed"
munge -n -S "$socket" | unmunge -S "$socket" >/dev/null || fail "munged does not answer"

host=$(hostname -s)
cat >"$SLURM_CONF" <<EOF
# A one-node Slurm on this machine, written by tools/scripts/slurm-sweep.sh.
ClusterName=local
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=6817
SlurmdPort=6818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
# Finished jobs stay visible to scontrol (there is no accounting to ask); a merge whose array
# failed is cancelled instead of pending for ever.
MinJobAge=3600
DependencyParameters=kill_invalid_depend
NodeName=$host NodeAddr=127.0.0.1 CPUs=$NODE_CPUS State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

echo "== slurmctld and slurmd ($(slurmctld -V), node $host, $NODE_CPUS CPUs)"
$sudo env SLURM_CONF="$SLURM_CONF" slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start"
$sudo env SLURM_CONF="$SLURM_CONF" slurmd -f "$SLURM_CONF" || fail "slurmd did not start"
sleep 0.5
for d in slurmctld slurmd; do
    pid=$(pid_of "$tmp/$d.pid")
    [ -n "$pid" ] && alive "$pid" || fail "$d is not running"
done
state=""
for i in $(seq 120); do
    state=$(sinfo -h -N -n "$host" -o '%t' 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.5
done
[ "$state" = idle ] || fail "node $host is '$state', not idle"
sinfo

# The sweep as a job array and the merge after it, as in docs/cluster/README.md.
rm -rf "$OUT"/part-* "$OUT/merged" "$OUT/local" "$OUT/logs"
mkdir -p "$OUT/logs"
jobenv="ALL,PATH=$(dirname "$PRNN_COSIM"):$PATH,FMU=$FMU"
echo "== sbatch --array=$ARRAY --cpus-per-task=$CPUS_PER_TASK docs/cluster/sweep.sbatch $SWEEP $OUT"
start=$EPOCHREALTIME
array_id=$(sbatch --parsable --array="$ARRAY" --cpus-per-task="$CPUS_PER_TASK" \
    --export="$jobenv" --output="$OUT/logs/prnn-sweep-%A_%a.log" \
    docs/cluster/sweep.sbatch "$SWEEP" "$OUT")
array_id=${array_id%%;*}
merge_id=$(sbatch --parsable --dependency=afterok:"$array_id" --job-name=prnn-merge \
    --export="$jobenv" --output="$OUT/logs/prnn-merge-%j.log" \
    --wrap "prnn-cosim sweep-merge $OUT/part-* --out $OUT/merged")
merge_id=${merge_id%%;*}
echo "array job $array_id, merge job $merge_id"
deadline=$((SECONDS + TIMEOUT))
while [ -n "$(squeue -h -j "$array_id,$merge_id")" ]; do
    [ $SECONDS -lt $deadline ] || { squeue >&2; fail "jobs still queued after $TIMEOUT s"; }
    sleep 0.2
done
slurm_wall=$(elapsed "$start")

# Every task and the merge must have completed; else their logs.
states=$(scontrol show job -o "$array_id"; scontrol show job -o "$merge_id")
echo "$states" >"$OUT/logs/jobs.txt"
bad=$(echo "$states" | grep -v 'JobState=COMPLETED' || true)
if [ -n "$bad" ]; then
    while read -r line; do
        job=$(echo "$line" | grep -oE '^JobId=[0-9]+' | cut -d= -f2)
        task=$(echo "$line" | grep -oE 'ArrayTaskId=[0-9,-]+' | cut -d= -f2 || true)
        echo "job $job${task:+ (task $task of array $array_id)}:" \
            "$(echo "$line" | grep -oE 'JobState=[A-Z_]+|Reason=[^ ]+|ExitCode=[0-9:]+' | xargs)" >&2
        log=$OUT/logs/prnn-merge-$job.log
        [ -z "$task" ] || log=$OUT/logs/prnn-sweep-${array_id}_$task.log
        [ -f "$log" ] && { echo "--- $log" >&2; cat "$log" >&2; }
    done <<<"$bad"
    fail "some jobs did not complete"
fi
tasks=$(echo "$states" | grep -c "ArrayJobId=$array_id ")
echo "== $tasks array tasks and the merge completed in ${slurm_wall} s"
stop_slurm

echo "== local: prnn-cosim sweep $SWEEP --out $OUT/local --threads 2"
start=$EPOCHREALTIME
"$PRNN_COSIM" sweep "$SWEEP" --out "$OUT/local" --threads 2 --fmu "$FMU" >"$OUT/logs/local.log"
local_wall=$(elapsed "$start")

# runs.csv row for row: the header, then the rows in id order, compared as text.
merged=$OUT/merged/runs.csv
local=$OUT/local/runs.csv
[ "$(head -n 1 "$merged")" = "$(head -n 1 "$local")" ] || {
    diff <(head -n 1 "$merged" | tr , '\n') <(head -n 1 "$local" | tr , '\n') >&2 || true
    fail "the headers of $merged and $local differ"
}
col=$(head -n 1 "$merged" | tr , '\n' | grep -nx id | cut -d: -f1)
[ -n "$col" ] || fail "no id column in $merged"
order="in the same order"
if ! cmp -s <(tail -n +2 "$merged") <(tail -n +2 "$local"); then
    order="after sorting by id"
fi
sorted() { tail -n +2 "$1" | sort -t, -k"$col,$col"n; }
if ! cmp -s <(sorted "$merged") <(sorted "$local"); then
    diff <(sorted "$merged") <(sorted "$local") | head -n 20 >&2 || true
    fail "merged and local runs.csv differ"
fi
rows=$(tail -n +2 "$local" | wc -l)
[ "$rows" -gt 0 ] || fail "no rows in $local"
printf '== %d rows of %s equal in the merged Slurm result and the local run (%s)\n' \
    "$rows" "$(basename "$SWEEP")" "$order"
printf 'wall time: Slurm (%d array tasks of %d CPU, then the merge) %.1f s, local (2 threads) %.1f s\n' \
    "$tasks" "$CPUS_PER_TASK" "$slurm_wall" "$local_wall"
