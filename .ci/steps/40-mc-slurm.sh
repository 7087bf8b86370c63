#!/usr/bin/env bash
# Issue 23: a campaign on a real single-node Slurm against the local runner. Installs slurm-wlm
# and munge, starts munged, slurmctld and slurmd by hand on a private configuration (its own
# ports, state and munge socket under a temporary directory) and stops them by PID in a trap.
# Then: a small campaign (scenarios/campaigns/smoke.toml) run locally (--jobs 2) and merged;
# the same manifest as an array of four shards on Slurm, one shard cancelled (scancel) while
# it runs, its merge listing the missing runs; resubmitted (scripts/mc-slurm.sh submits only
# the unfinished shard and a merge); the two merges equal byte for byte.
# Wall time here: 13 s with the packages installed (load average 9 on 2 cores, 2026-12-24);
# installing slurm-wlm and munge on a fresh machine adds about 20 s.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib.sh

ci_apt_install slurm-wlm munge
# The workspace tests (run before the steps) built it; a build of plant-sim alone would unify
# other features and rebuild it.
sms=$PWD/target/release/sms-sim
[ -x "$sms" ] || cargo build --release -q --workspace --bins
echo "== installed and built after $SECONDS s"

work=$(mktemp -d "${TMPDIR:-/tmp}/sms-mc-slurm.XXXXXX")
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "mc-slurm step: $*" >&2
  tail -n 20 "$work"/*.out "$work"/*.log "$work"/slurm/slurm/*.log 2>/dev/null >&2 || true
  exit 1
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
host=$(hostname -s)
mkdir -p "$work"/{munge,ctld,d}
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --foreground --force --socket="$work/munge/socket" --key-file="$work/munge/munge.key" \
  --pid-file="$work/munge/pid" --log-file="$work/munge/log" --seed-file="$work/munge/seed" \
  >"$work/munged.out" 2>&1 &
pids+=($!)

cat > "$work/slurm.conf" <<CONF
ClusterName=smsci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=$(id -un)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
StateSaveLocation=$work/ctld
SlurmdSpoolDir=$work/d
SlurmctldPidFile=$work/ctld.pid
SlurmdPidFile=$work/d.pid
SlurmctldLogFile=$work/ctld.log
SlurmdLogFile=$work/d.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$work/slurm.conf
for _ in $(seq 50); do [ -S "$work/munge/socket" ] && break; sleep 0.1; done
slurmctld -D -i -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" >"$work/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
  sinfo -h -o %t 2>/dev/null | grep -qE '^idle' && break
  sleep 0.2
done
sinfo -h -o '%P %t %c' | grep -q idle || fail "no idle Slurm node"
echo "== Slurm up after $SECONDS s"

runs=32
"$sms" mc plan scenarios/campaigns/smoke.toml --runs "$runs" --seed 23 --out "$work/local"
"$sms" mc plan scenarios/campaigns/smoke.toml --runs "$runs" --seed 23 --out "$work/slurm"
"$sms" mc run "$work/local" --jobs 2
"$sms" mc merge "$work/local"
echo "== local campaign merged after $SECONDS s"

# Four shards; shard 2 is cancelled once it has finished a run and is still running.
out=$(SMS_SIM=$sms scripts/mc-slurm.sh "$work/slurm" 4)
echo "$out"
array=$(echo "$out" | awk '/^array/ {print $2}')
cancelled=no
for _ in $(seq 600); do
  state=$(squeue -h -j "${array}_2" -o %T 2>/dev/null || true)
  if [ "$state" = RUNNING ] && ls -d "$work"/slurm/run_000002 "$work"/slurm/run_000006 >/dev/null 2>&1; then
    scancel "${array}_2"
    cancelled=yes
    break
  fi
  [ -z "$state" ] && break
  sleep 0.05
done
[ "$cancelled" = yes ] || fail "shard 2 finished before it could be cancelled"
for _ in $(seq 600); do [ -z "$(squeue -h)" ] && break; sleep 0.2; done
missing=$("$sms" mc status "$work/slurm" --shards 4 || true)
echo "after the cancel, shards with missing runs: '$missing'"
[ "$missing" = 2 ] || fail "expected shard 2 unfinished"
grep -q "runs missing" "$work"/slurm/slurm/merge-*.log

# Resubmitted: only shard 2, then the merge.
out=$(SMS_SIM=$sms scripts/mc-slurm.sh "$work/slurm" 4)
echo "$out"
echo "$out" | grep -q '^array' || fail "no array resubmitted"
for _ in $(seq 600); do [ -z "$(squeue -h)" ] && break; sleep 0.2; done
"$sms" mc status "$work/slurm"
for f in runs.csv stats.json envelopes.csv figures/cdf_final_error.png figures/envelopes.png figures/sensitivity.png; do
  cmp "$work/local/$f" "$work/slurm/$f" || fail "$f differs between the local and the Slurm merge"
done
echo "mc on Slurm: the merge is byte-identical to the local runner's ($runs runs, 4 shards, one cancelled and resubmitted)"
