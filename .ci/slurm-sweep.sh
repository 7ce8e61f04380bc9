#!/usr/bin/env bash
# CI stage: `trainer sweep` on a real single-node Slurm (Debian's slurm-wlm and munge).
# Installs the packages, starts munged, slurmctld and slurmd for localhost with 2 CPUs,
# submits a tiny sweep (2 recipes x 2 seeds), checks `sweep status` and `sweep collect`,
# then cancels a running task, resubmits it and checks that it resumed from its checkpoint
# to the same end as an uninterrupted run; bad input last. The daemons are stopped on exit.
# Skips, saying so, where the packages cannot be installed; fails on anything else.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

need=(sbatch squeue scancel slurmctld slurmd munged)
missing() { for c in "${need[@]}"; do command -v "$c" >/dev/null 2>&1 || return 0; done; return 1; }
if missing; then
    sudo=""
    if [ "$(id -u)" != 0 ]; then sudo="sudo -n"; fi
    if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq slurm-wlm munge; } >/dev/null 2>&1; then
        echo "SKIP: the Slurm stage needs Debian's slurm-wlm and munge, which cannot be installed here"
        exit 0
    fi
fi
if [ "$(id -u)" != 0 ]; then
    echo "SKIP: the single-node Slurm of this stage runs its daemons as root"
    exit 0
fi

# RINAV_TRAINER: a trainer binary already built (CI passes the test stage's); else a release build.
trainer="${RINAV_TRAINER:-}"
if [ -z "$trainer" ]; then
    cargo build --release -q -p trainer
    trainer="$repo/target/release/trainer"
fi
work=$(mktemp -d /tmp/rinav-slurm.XXXXXX)
chmod 0755 "$work"
host=$(hostname -s)
export SLURM_CONF="$work/slurm.conf"

stop_daemons() {
    for pid in "$work/slurmd.pid" "$work/slurmctld.pid" "$work/munge/munged.pid"; do
        [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null || true
    done
}
trap stop_daemons EXIT

echo "-- munge (as the munge user, with a generated key)"
# munged wants its key in a private folder and its socket in one everybody may enter.
install -d -o munge -g munge -m 0700 "$work/munge-key"
install -d -o munge -g munge -m 0755 "$work/munge"
dd if=/dev/urandom bs=1 count=1024 of="$work/munge-key/munge.key" 2>/dev/null
chown munge:munge "$work/munge-key/munge.key"
chmod 0400 "$work/munge-key/munge.key"
runuser -u munge -- munged --key-file="$work/munge-key/munge.key" --socket="$work/munge/munge.socket" \
    --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/seed"

echo "-- slurm.conf for $host, 2 CPUs"
mkdir -p "$work/state" "$work/spool"
cat >"$SLURM_CONF" <<EOF
ClusterName=rinav-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/munge.socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
KillWait=30
NodeName=$host CPUs=2 RealMemory=4000 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do sinfo -h -o %T 2>/dev/null | grep -qx idle && break; sleep 1; done
sinfo

# Waits for job $1 to leave the queue, at most $2 seconds.
wait_job() {
    for _ in $(seq "$2"); do
        [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
        sleep 1
    done
    echo "FAIL: job $1 still queued after $2 s"; squeue; tail -n 20 "$work"/*/logs/* || true
    return 1
}

# Waits until the one task of sweep $1 has a checkpoint of 2 or more iterations.
wait_iteration() {
    for _ in $(seq 300); do
        iteration=$("$trainer" sweep status "$1" | awk '{print $2}')
        [ "$iteration" != "-" ] && [ "$iteration" -ge 2 ] && return 0
        sleep 1
    done
    echo "FAIL: no checkpoint of 2 iterations in $1 after 300 s"
    return 1
}

budget=(--iterations 3 --steps-per-iteration 2000 --il-steps 200 --cpus-per-task 1 --mem 1G --time 00:10:00 --max-running 2)

echo "-- a sweep of 2 recipes x 2 seeds as one array job"
"$trainer" sweep plan --recipes CPO123,s10+CPO --seeds 1,2 "${budget[@]}" --out "$work/sweep"
job=$(sbatch --parsable "$work/sweep/sweep.sbatch")
wait_job "$job" 600
"$trainer" sweep status "$work/sweep" | tee "$work/status.txt"
[ "$(awk '$3 == "done"' "$work/status.txt" | wc -l)" = 4 ] || { echo "FAIL: not every task is done"; exit 1; }
"$trainer" sweep collect "$work/sweep" --episodes 2
test -s "$work/sweep/results.json" && test -s "$work/sweep/results.md" && test -s "$work/sweep/bars.png"

echo "-- scancel a running task, resubmit, and compare with an uninterrupted run"
long=(--recipes CPO123 --seeds 3 --iterations 8 --steps-per-iteration 2000 --il-steps 200 --set checkpoint_every=1)
"$trainer" sweep plan "${long[@]}" --cpus-per-task 2 --mem 1G --time 00:10:00 --out "$work/cut"
"$trainer" sweep plan "${long[@]}" --out "$work/whole"
job=$(sbatch --parsable "$work/cut/sweep.sbatch")
wait_iteration "$work/cut"
# scancel sends SIGTERM to the job's processes: the trainer ends its iteration with a
# checkpoint, and the batch script waits for it.
scancel "$job"
wait_job "$job" 120
"$trainer" sweep status "$work/cut" | tee "$work/cut-status.txt"
awk '$3 == "stopped"' "$work/cut-status.txt" | grep -q . || { echo "FAIL: the cancelled task did not stop with a checkpoint"; exit 1; }
stopped_at=$(awk '{print $2}' "$work/cut-status.txt")
job=$(sbatch --parsable --array=0 "$work/cut/sweep.sbatch")
"$trainer" sweep run "$work/whole" --jobs 1
wait_job "$job" 600
metrics() { cut -d, -f1-14 "$1/tasks/000-CPO123-s3/rl/metrics.csv"; }
if ! diff <(metrics "$work/cut") <(metrics "$work/whole"); then
    echo "FAIL: the resumed task's metrics differ from the uninterrupted run's"; exit 1
fi
cmp "$work/cut/tasks/000-CPO123-s3/policy-f32.postcard" "$work/whole/tasks/000-CPO123-s3/policy-f32.postcard"
echo "resumed from iteration $stopped_at of 8: metrics and policy identical to the uninterrupted run"

echo "-- the time-limit warning (--signal=B:USR1): a clean checkpoint, then a requeue that resumes"
"$trainer" sweep plan "${long[@]}" --cpus-per-task 2 --mem 1G --time 00:10:00 --out "$work/warned"
job=$(sbatch --parsable "$work/warned/sweep.sbatch")
wait_iteration "$work/warned"
scancel --batch --signal=USR1 "$job"
wait_job "$job" 600
"$trainer" sweep status "$work/warned" | tee "$work/warned-status.txt"
awk '$3 == "done"' "$work/warned-status.txt" | grep -q . || { echo "FAIL: the warned task did not finish after its requeue"; exit 1; }
grep -q "stopped after iteration" "$work/warned/logs/task-0.out" || { echo "FAIL: the warned task did not stop cleanly"; exit 1; }
diff <(metrics "$work/warned") <(metrics "$work/whole")
cmp "$work/warned/tasks/000-CPO123-s3/policy-f32.postcard" "$work/whole/tasks/000-CPO123-s3/policy-f32.postcard"
echo "stopped cleanly at $(grep -o 'stopped after iteration [0-9]*' "$work/warned/logs/task-0.out"), requeued, resumed: identical"

echo "-- bad input: clear errors, nothing else lost"
if "$trainer" sweep plan --recipes CPO9 --seeds 1 --out "$work/bad" 2>"$work/err.txt"; then exit 1; fi
grep -q "unknown recipe CPO9" "$work/err.txt"
if "$trainer" sweep plan --recipes CPO123 --set max_kll=1 --out "$work/bad" 2>"$work/err.txt"; then exit 1; fi
grep -q "unknown setting \`max_kll\`" "$work/err.txt"
sed -i 's/"version": 1/"version": 99/' "$work/whole/sweep.json"
if "$trainer" sweep status "$work/whole" 2>"$work/err.txt"; then exit 1; fi
grep -q "version 99; this trainer reads version 1" "$work/err.txt"
printf 'garbage' >"$work/sweep/tasks/000-CPO123-s1/rl/checkpoint.bin"
"$trainer" sweep status "$work/sweep" | tee "$work/status.txt"
awk '$1 == 0 && $3 == "failed"' "$work/status.txt" | grep -q checkpoint.bin
[ "$(awk '$3 == "done"' "$work/status.txt" | wc -l)" = 3 ]
"$trainer" sweep collect "$work/sweep" --episodes 2 | grep -q "Task 0 left out"
stop_daemons
sleep 2
rm -rf "$work"  # kept when a check fails, for its logs
echo "Slurm sweep stage passed"
