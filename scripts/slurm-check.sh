#!/usr/bin/env bash
# A real test on a real Slurm (issue 21): a one-node cluster on localhost (Debian's slurm-wlm and munge,
# installed if missing), the sweep below submitted through scripts/ridesweep.sbatch as an array of 4,
# one task's job requeued (killed by the scheduler) once it has finished a batch, then released so it
# resumes; then `ridesweep shards`, `ridesweep merge`, and the merged tables compared with an unsharded
# run row for row (scripts/compare_runs.py). Everything it starts, it stops (on any exit).
#
#   scripts/slurm-check.sh [RIDESWEEP_BINARY]     (default: $CARGO_TARGET_DIR/release/ridesweep)
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
bin=$(realpath "${1:-${CARGO_TARGET_DIR:-target}/release/ridesweep}")
[ -x "$bin" ] || { echo "slurm-check: no ridesweep binary at $bin; build it (cargo build --release) or name it" >&2; exit 2; }
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq slurm-wlm munge >/dev/null
fi
python3 -c "import pyarrow" 2>/dev/null || python3 -m pip install -q --disable-pip-version-check pyarrow

work=$(mktemp -d /tmp/slurm-check.XXXXXX)
chmod 755 "$work"  # munged wants its socket folder searchable by all
export SLURM_CONF="$work/slurm.conf"
stop() {
  set +e
  scancel --quiet --full "${job:-0}" 2>/dev/null
  for daemon in slurmd slurmctld munged; do
    [ -f "$work/$daemon.pid" ] && kill "$(cat "$work/$daemon.pid")" 2>/dev/null
  done
  sleep 1
  for daemon in slurmd slurmctld munged; do
    [ -f "$work/$daemon.pid" ] && kill -9 "$(cat "$work/$daemon.pid")" 2>/dev/null
  done
  rm -rf "$work"
}
trap stop EXIT
fail() {
  echo "slurm-check: FAILED: $*" >&2
  for log in "$work"/slurmctld.log "$work"/slurmd.log "$work"/task-*.out; do
    [ -f "$log" ] && { echo "--- $log"; tail -20 "$log"; } >&2
  done
  exit 1
}

# munge, with its own key and socket (nothing of the machine's is touched).
dd if=/dev/urandom of="$work/munge.key" bs=1 count=1024 status=none
chmod 400 "$work/munge.key"
munged --key-file="$work/munge.key" --socket="$work/munge.sock" --pid-file="$work/munged.pid" \
  --log-file="$work/munged.log" --seed-file="$work/munge.seed"

# One node, this machine, on ports of its own.
host=$(hostname -s)
memory_mb=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.8 }' /proc/meminfo)
mkdir -p "$work/state" "$work/spool"
cat >"$SLURM_CONF" <<EOF
ClusterName=ridesweepcheck
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge.sock
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
KillWait=2
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$memory_mb State=UNKNOWN
PartitionName=check Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -i
slurmd
for _ in $(seq 1 50); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.2; done
sinfo -h -o %T | grep -q idle || fail "the node did not come up"

# The sweep: 4 subjects × 2 postures = 8 variants, two per shard, one batch each (about 2 s each on
# one core), so a shard can be caught between its batches.
cat >"$work/sweep.toml" <<'EOF'
schema_version = 1
name = "slurm_check"

[population]
subjects = ["ansur_F05", "ansur_F50", "ansur_M50", "ansur_M95"]

[seat]
postures = ["erect_high", "slouched_high"]

[excitation]
kind = "random_wideband"
axis = "z"
band_hz = [0.5, 20.0]
rms_mps2 = 1.0
settling_s = 1.0
phase_in_s = 1.0
duration_s = 60.0
seed = 21

[solver]
time_step_s = 0.001
precision = "f64"
batch_variants = 1

[output]
sample_rate_hz = 200.0
welch_segment_s = 5.12
timeseries = false
EOF
out="$work/sharded"
export PATH="$(dirname "$bin"):$PATH"
job=$(sbatch --parsable --array=1-4 --cpus-per-task=1 --mem-per-cpu=200M --open-mode=append \
  --output="$work/task-%a.out" --chdir="$work" "$repo/scripts/ridesweep.sbatch" "$work/sweep.toml" "$out")
echo "slurm-check: submitted job array $job (4 tasks)"

# Task 2 finishes its first batch: the scheduler kills it (requeue), then lets it start again at once.
for _ in $(seq 1 600); do [ -e "$out/shard-2-of-4/.parts/batch-000000.done" ] && break; sleep 0.05; done
[ -e "$out/shard-2-of-4/.parts/batch-000000.done" ] || fail "task 2 finished no batch in 30 s"
[ -e "$out/shard-2-of-4/manifest.json" ] && fail "task 2 finished before it could be killed; lengthen the sweep"
scontrol requeue "${job}_2"
echo "slurm-check: task 2 requeued after its first batch"
sleep 1
scontrol update jobid="${job}_2" StartTime=now

for _ in $(seq 1 600); do
  [ -z "$(squeue -h -j "$job" -o %i 2>/dev/null)" ] && break
  sleep 0.5
done
[ -z "$(squeue -h -j "$job" -o %i)" ] || fail "the array did not finish in 5 minutes"
restarts=$(scontrol show job "${job}_2" | grep -o 'Restarts=[0-9]*' | cut -d= -f2)
[ "${restarts:-0}" -ge 1 ] || fail "task 2 was not restarted (Restarts=${restarts:-?})"
grep -q '"resumed": true' "$out/shard-2-of-4/manifest.json" || fail "task 2 did not resume its finished batch"
echo "slurm-check: task 2 restarted $restarts time(s) and resumed its finished batch"

ridesweep shards "$out" --sweep "$work/sweep.toml" | tee "$work/shards.txt"
grep -q "all 4 shards are done" "$work/shards.txt" || fail "not every shard is done"
ridesweep --quiet merge "$out"
ridesweep --quiet --threads 2 run "$work/sweep.toml" --out "$work/whole" --backend cpu
python3 "$repo/scripts/compare_runs.py" "$work/whole" "$out" || fail "the merged run differs from the unsharded one"
echo "slurm-check: passed"
