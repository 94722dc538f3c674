#!/usr/bin/env bash
# A real single-node Slurm on this machine runs scripts/slurm/longmotion-array.sbatch: munged,
# slurmctld and slurmd on localhost (private ports, socket and state in a temporary folder;
# cgroup-free plugins), a 4-task array over 40 two-second walks in 5 generated rooms, one task
# cancelled mid-way and resubmitted. Checks that the merged index has every request exactly once,
# that no temporary file is left and that every output equals a single-process `longmotion batch`
# run of the same list byte for byte. Installs nothing (scripts/setup.sh installs slurm-wlm and
# munge); skips with a message where they are missing or Slurm cannot start. Every wait has a
# timeout; every daemon it started is stopped on any exit.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
LONGMOTION=${LONGMOTION:-$ROOT/build/longmotion}
T0=$SECONDS

skip() { echo "test_slurm: SKIPPED: $*"; exit 0; }
fail() { echo "test_slurm: FAILED: $*" >&2; FAILED=1; exit 1; }
for b in munged slurmctld slurmd sbatch squeue scancel sinfo jq; do
  command -v "$b" >/dev/null || skip "$b not found (bash scripts/setup.sh installs slurm-wlm, munge and jq)"
done
[ -x "$LONGMOTION" ] || fail "$LONGMOTION not built (bash scripts/setup.sh)"

D=$(mktemp -d /tmp/longmotion-slurm.XXXXXX)
FAILED=0
JOBIDS=()
# wait_for SECONDS WHAT COMMAND...: polls COMMAND every 0.2 s; fails after SECONDS.
wait_for() {
  local limit=$1 what=$2 end=$((SECONDS + $1))
  shift 2
  until "$@" >/dev/null 2>&1; do
    [ "$SECONDS" -lt "$end" ] || fail "timed out after ${limit} s waiting for $what"
    sleep 0.2
  done
}
pid_alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }
# stop PIDFILE: TERM, up to 10 s, then KILL.
stop() {
  pid_alive "$1" || return 0
  local pid end=$((SECONDS + 10))
  pid=$(cat "$1")
  kill "$pid" 2>/dev/null || true
  while kill -0 "$pid" 2>/dev/null && [ "$SECONDS" -lt "$end" ]; do sleep 0.2; done
  kill -9 "$pid" 2>/dev/null || true
}
cleanup() {
  local rc=$?
  set +e
  if [ ${#JOBIDS[@]} -gt 0 ] && pid_alive "$D/slurmctld.pid"; then
    [ "$rc" -ne 0 ] && squeue -o "%i %T %r"
    scancel "${JOBIDS[@]}" 2>/dev/null
    local end=$((SECONDS + 15))
    while [ -n "$(squeue -h 2>/dev/null)" ] && [ "$SECONDS" -lt "$end" ]; do sleep 0.2; done
  fi
  stop "$D/slurmd.pid"
  stop "$D/slurmctld.pid"
  stop "$D/munged.pid"
  if [ "$rc" -ne 0 ] || [ "$FAILED" -ne 0 ]; then
    for f in "$D"/slurmctld.log "$D"/slurmd.log "$D"/task_*.out; do
      [ -f "$f" ] && { echo "--- $f (last lines)"; tail -n 15 "$f"; }
    done
  fi
  rm -rf "$D"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM
trap 'echo "test_slurm: FAILED: line $LINENO: $BASH_COMMAND" >&2' ERR

# Two free TCP ports on 127.0.0.1 for slurmctld and slurmd.
port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
P=$((20000 + $$ % 20000))
while ! port_free "$P" || ! port_free $((P + 1)); do P=$((P + 2)); done

mkdir -p "$D/munge" "$D/state" "$D/spool" "$D/out" "$D/ref"
chmod 700 "$D"
dd if=/dev/urandom of="$D/munge.key" bs=1024 count=1 status=none
chmod 400 "$D/munge.key"
munged -f --key-file="$D/munge.key" --socket="$D/munge/munge.socket" --log-file="$D/munged.log" \
  --pid-file="$D/munged.pid" --seed-file="$D/munged.seed" || skip "munged does not start (see its message above)"
wait_for 10 "munged's socket" test -S "$D/munge/munge.socket"

cat > "$D/slurm.conf" <<EOF
ClusterName=longmotion-test
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$P
SlurmdPort=$((P + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/munge/munge.socket
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
KillWait=2
StateSaveLocation=$D/state
SlurmdSpoolDir=$D/spool
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmctldLogFile=$D/slurmctld.log
SlurmdLogFile=$D/slurmd.log
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=10 State=UP
EOF
export SLURM_CONF=$D/slurm.conf
slurmctld -c -f "$SLURM_CONF" || skip "slurmctld does not start"
slurmd -N localhost -f "$SLURM_CONF" || skip "slurmd does not start"
node_idle() { [ "$(sinfo -h -N -o %T 2>/dev/null)" = idle ]; }
end=$((SECONDS + 30))
until node_idle; do [ "$SECONDS" -lt "$end" ] || skip "the Slurm node did not come up in 30 s ($D/slurmd.log)"; sleep 0.2; done
echo "test_slurm: Slurm up on 127.0.0.1:$P in $((SECONDS - T0)) s"

# 40 two-second walks in 5 rooms, JSON + npz each; the single-process reference run.
JOBS=$D/jobs.jsonl
"$LONGMOTION" batch-plan --out "$JOBS" --rooms 5 --walks 8 --lengths 2 --no-sits --outputs json,npz
[ "$(wc -l < "$JOBS")" -eq 40 ] || fail "batch-plan wrote $(wc -l < "$JOBS") requests, not 40"
"$LONGMOTION" batch "$JOBS" --out "$D/ref" --threads 2 --quiet

# The array: 4 tasks of one CPU each; task 1 is cancelled after its second request, then resubmitted.
submit() {
  sbatch --parsable --array="$1" -c 1 --mem=500M --time=5 -o "$D/task_%a.out" \
    --export=ALL,LONGMOTION="$LONGMOTION" scripts/slurm/longmotion-array.sbatch "$JOBS" "$D/out" 4
}
JOBIDS+=("$(submit 0-3)")
index_lines() { [ -f "$D/out/index/1-of-4.jsonl" ] && [ "$(wc -l < "$D/out/index/1-of-4.jsonl")" -ge "$1" ]; }
wait_for 90 "task 1's second request" index_lines 2
scancel "${JOBIDS[0]}_1"
task1_gone() { ! squeue -h -o %i | grep -qx "${JOBIDS[0]}_1"; }
wait_for 30 "the cancelled task to end" task1_gone
done_before=$(wc -l < "$D/out/index/1-of-4.jsonl")
[ "$done_before" -lt 10 ] || fail "task 1 finished all its 10 requests before it was cancelled"
JOBIDS+=("$(submit 1)")
queue_empty() { [ -z "$(squeue -h)" ]; }
wait_for 150 "the array and the resubmitted task" queue_empty
grep -q "(${done_before} skipped)" "$D/task_1.out" || fail "the resubmitted task did not skip the $done_before requests done before"

# Every request once, complete, no temporaries; outputs equal the reference byte for byte.
merged=$("$LONGMOTION" batch-merge "$D/out" --jobs "$JOBS" --json) || fail "batch-merge: $merged"
[ "$(jq -r '"\(.requests) \(.ok) \(.failed) \(.missing)"' <<< "$merged")" = "40 40 0 0" ] || fail "merged: $merged"
[ "$(jq -r .line "$D/out/index.jsonl" | sort -u | wc -l)" -eq 40 ] || fail "index.jsonl does not hold 40 distinct lines"
[ "$(wc -l < "$D/out/index.jsonl")" -eq 40 ] || fail "index.jsonl holds more than one record per line"
[ -z "$(find "$D/out" -name '*.tmp*')" ] || fail "temporary files left: $(find "$D/out" -name '*.tmp*')"
n=0
for f in "$D"/ref/*.json "$D"/ref/*.npz; do
  cmp -s "$f" "$D/out/$(basename "$f")" || fail "$(basename "$f") differs from the single-process run"
  n=$((n + 1))
done
[ "$n" -eq 80 ] || fail "the reference run wrote $n outputs, not 80"
echo "test_slurm: ok: 4-task array, task 1 cancelled after $done_before of 10 requests and resubmitted;" \
  "40 requests once each, 80 outputs equal to one process's ($((SECONDS - T0)) s)"
