#!/usr/bin/env bash
# The Slurm recipes of examples/cluster under a real Slurm: a single-node cluster of Debian's
# slurm-wlm (munged, slurmctld and slurmd on this machine, on loopback ports, in a temporary
# directory), started and stopped here. Submits, as a user would:
#   - the job array of three shards (array.sbatch) and its dependent merge job (merge.sbatch);
#   - the MPI job (mpi.sbatch) with two ranks;
# and checks that each gives the single process's report (and the array its records).
# Exits 77 (ctest: skipped), saying why, where the packages are absent.
# Usage: slurm_test.sh SAA WORKDIR
set -euo pipefail
saa=$1
work=$2
here=$(cd "$(dirname "$0")" && pwd)
recipes=$here/../../examples/cluster

for tool in munged slurmctld slurmd sbatch squeue sinfo scontrol mpirun; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "SKIP: $tool not found: install Debian's slurm-wlm, munge and openmpi-bin (scripts/bootstrap ci does)"
    exit 77
  fi
done

rm -rf "$work"
mkdir -p "$work"/{munge,state,spool,log,job}
work=$(cd "$work" && pwd)
pids=()
stop() {
  scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
}
trap stop EXIT
fail() {
  echo "FAIL: $*"
  for f in "$work"/log/*.log; do echo "--- $f"; tail -20 "$f"; done
  exit 1
}
# A free TCP port on loopback, for each daemon.
port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

# munge, with a key of its own and its socket here.
dd if=/dev/urandom bs=1 count=1024 of="$work/munge/munge.key" 2>/dev/null
chmod 400 "$work/munge/munge.key"
chmod 700 "$work/munge"
socket=$work/munge/munge.socket
munged --force --key-file="$work/munge/munge.key" --socket="$socket" --pid-file="$work/munge/munged.pid" \
  --log-file="$work/log/munged.log" --seed-file="$work/munge/munged.seed"
for _ in $(seq 100); do [ -s "$work/munge/munged.pid" ] && break; sleep 0.05; done
pids+=("$(cat "$work/munge/munged.pid")")

node=$(hostname -s)
cpus=$(nproc)
user=$(id -un)
cat >"$work/slurm.conf" <<EOF
ClusterName=saa-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$(port)
SlurmdPort=$(port)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
SchedulerType=sched/builtin
MaxArraySize=1001
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE:4
EOF
export SLURM_CONF=$work/slurm.conf
slurmctld -c -f "$SLURM_CONF" || fail "slurmctld did not start"
for _ in $(seq 100); do [ -s "$work/slurmctld.pid" ] && break; sleep 0.05; done
pids+=("$(cat "$work/slurmctld.pid")")
slurmd -f "$SLURM_CONF" || fail "slurmd did not start"
for _ in $(seq 100); do [ -s "$work/slurmd.pid" ] && break; sleep 0.05; done
pids+=("$(cat "$work/slurmd.pid")")
up=no
for _ in $(seq 300); do
  if sinfo --noheader --responding --states=idle,mixed,allocated --format=%n 2>/dev/null | grep -qx "$node"; then up=yes; break; fi
  sleep 0.1
done
[ "$up" = yes ] || fail "the node never came up: $(sinfo 2>&1)"
echo "slurm: $(sinfo --version), node $node with $cpus CPUs, up"

# Waits for a job (and its array tasks) to leave the queue; fails unless every part completed.
wait_job() {
  local id=$1 what=$2
  for _ in $(seq 1200); do
    if [ -z "$(squeue --noheader --jobs="$id" 2>/dev/null)" ]; then break; fi
    sleep 0.25
  done
  [ -z "$(squeue --noheader --jobs="$id" 2>/dev/null)" ] || fail "$what: still queued after 5 minutes: $(squeue --jobs="$id")"
  local states
  states=$(scontrol show job "$id" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' ')
  case "$states" in
    "JobState=COMPLETED ") ;;
    *) fail "$what: $states" ;;
  esac
}
# The report without what depends on the run (wall time, threads, solve times) and on where it ran.
comparable() {
  python3 - "$1" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
for k in ("wall_time_s", "threads"):
    r.pop(k, None)
for a in r["avoiders"].values():
    a.pop("solve_time_us", None)
print(json.dumps(r, sort_keys=True))
EOF
}
records() {
  python3 - "$1" <<'EOF'
import json, sys
for line in open(sys.argv[1]):
    r = json.loads(line)
    r.pop("solve_time_mean_us"), r.pop("solve_time_max_us")
    print(json.dumps(r, sort_keys=True))
EOF
}

cd "$work/job"
cat >campaign.json <<'EOF'
{"campaign": {"encounters": 48, "block_size": 8, "avoiders": ["none", "guidance", "field"],
              "distribution": {"duration_s": 8.0}},
 "perception": {"mode": "ground_truth"}}
EOF
"$saa" campaign campaign.json --threads 2 --out single.json --records single.jsonl >/dev/null 2>&1
export SAA=$saa SAA_PARTS_DIR=$work/job/parts SAA_OUT=$work/job/array.json SAA_RECORDS=$work/job/array.jsonl
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# The job array of three shards, and the merge that waits for it.
array=$(sbatch --parsable --array=0-2 --cpus-per-task=1 --time=10 --output="$work/job/shard-%a.out" \
  "$recipes/array.sbatch" campaign.json) || fail "sbatch array.sbatch"
merge=$(sbatch --parsable --dependency=afterok:"$array" --time=10 --output="$work/job/merge.out" \
  "$recipes/merge.sbatch") || fail "sbatch merge.sbatch"
echo "slurm: job array $array (3 shards), merge job $merge after it"
wait_job "$array" "the job array"
wait_job "$merge" "the merge job"
[ "$(comparable array.json)" = "$(comparable single.json)" ] || fail "the job array's merged report is not the single run's"
[ "$(records array.jsonl)" = "$(records single.jsonl)" ] || fail "the job array's merged records are not the single run's"
echo "ok   the job array of three shards and its merge job give the single run's report and records"

# The MPI job: two ranks on the one node.
mpi=$(sbatch --parsable --nodes=1 --ntasks=2 --ntasks-per-node=2 --cpus-per-task=1 --time=10 --output="$work/job/mpi.out" \
  --export=ALL,SAA_OUT="$work/job/mpi.json",SAA_MPIRUN_ARGS=--oversubscribe "$recipes/mpi.sbatch" campaign.json) ||
  fail "sbatch mpi.sbatch"
echo "slurm: MPI job $mpi (2 ranks)"
wait_job "$mpi" "the MPI job"
grep -q "2 MPI rank(s)" mpi.out || fail "the MPI job did not run on two ranks: $(cat mpi.out)"
[ "$(comparable mpi.json)" = "$(comparable single.json)" ] || fail "the MPI job's report is not the single run's"
echo "ok   the MPI job with two ranks gives the single run's report"
echo "all checks passed"
