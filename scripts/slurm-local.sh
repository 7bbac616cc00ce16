#!/usr/bin/env bash
# Runs a sweep as a Slurm array on a single-node Slurm started on this machine (slurmctld and
# slurmd, with munge for authentication), to check `objnav sweep --slurm` end to end without a
# cluster. Needs root and Debian's slurmctld, slurmd, slurm-client and munge packages (it
# installs them with apt-get when they are missing). The daemons' configuration, key and state
# live in a temporary folder, and the daemons are stopped when it exits; the runs, their
# evaluations and the tasks' logs go to the sweep's `out` folder, as on a cluster. Runs already
# done there are skipped by the tasks (the script says how many before it submits): remove
# the folder first to train them all again. See docs/EXPERIMENTS.md.
#
#   scripts/slurm-local.sh [SWEEP.toml] [TASKS]     (default: configs/sweep-quick.toml, 2)
set -euo pipefail
cd "$(dirname "$0")/.."

sweep=${1:-configs/sweep-quick.toml}
tasks=${2:-2}
bin=${OBJNAV:-target/release/objnav}
[ -x "$bin" ] || cargo build --release --locked -p objnav
if ! command -v slurmctld > /dev/null || ! command -v munged > /dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge > /dev/null
fi

work=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
    rm -rf "$work"
}
trap cleanup EXIT

# munge: a key of this run's own, a socket in the work folder.
mkdir -p "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
    --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
    --seed-file="$work/munge/seed"
pids+=("$(cat "$work/munge/munged.pid")")

host=$(hostname -s)
mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.9) }' /proc/meminfo)
mkdir -p "$work/spool" "$work/state"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=objnav-local
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmdSpoolDir=$work/spool
StateSaveLocation=$work/state
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ReturnToService=2
NodeName=$host CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 60); do
    [ -f "$work/slurmctld.pid" ] && [ -f "$work/slurmd.pid" ] && break
    sleep 0.5
done
pids+=("$(cat "$work/slurmctld.pid")" "$(cat "$work/slurmd.pid")")
for _ in $(seq 1 60); do
    sinfo -h -o %T 2> /dev/null | grep -Eq '^idle' && break
    sleep 1
done
sinfo

before=$("$bin" sweep "$sweep" --dry-run | tail -n +2 | grep -c ' done ' || true)
echo "runs of $sweep already done before submitting (the tasks skip them): $before"
"$bin" sweep "$sweep" --slurm "$work/sweep.sbatch" --tasks "$tasks" --time 00:30:00 --eval
grep 'sweep ' "$work/sweep.sbatch"
sbatch --wait "$work/sweep.sbatch"
echo "jobs left in the queue: $(squeue -h | wc -l)"
after=$("$bin" sweep "$sweep" --dry-run)
echo "$after"
if tail -n +2 <<< "$after" | grep -vq ' done '; then
    echo "error: some runs of the sweep are not done" >&2
    exit 1
fi
# Each task evaluated its runs (`--eval` in the array script): every run has its selection.
missing=0
while read -r _ _ dir; do
    if [ ! -f "$dir/selection.json" ]; then
        echo "error: $dir was not evaluated (no selection.json)" >&2
        missing=1
    fi
done < <(tail -n +2 <<< "$after")
[ "$missing" = 0 ] || exit 1
echo "every run of $sweep is done and evaluated; the tasks' logs are in the sweep's slurm/ folder"
