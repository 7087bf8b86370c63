#!/usr/bin/env bash
# Run a planned campaign on Slurm (issue 23): one array job of K shards, each task
# `sms-sim mc run DIR --shard $SLURM_ARRAY_TASK_ID/K` on the cores Slurm gives it, then one
# merge job that waits for the whole array (afterany: it merges whatever finished and lists the
# rest). Submitting again finishes only what is missing: only the shards that still have
# unfinished runs are submitted (none: only the merge).
#
# Usage: scripts/mc-slurm.sh DIR K [sbatch options...]
#   DIR  a campaign directory written by `sms-sim mc plan` (on a file system the nodes share)
#   K    number of shards; the array's largest index K - 1 must be below the site's MaxArraySize
#   e.g. scripts/mc-slurm.sh out/mc 64 --partition=batch --time=02:00:00 --cpus-per-task=4
# Environment: SMS_SIM (the sms-sim binary; default: target/release/sms-sim beside this script,
# else sms-sim on PATH). Prints the array and merge job ids ("array JOB" / "merge JOB").
set -euo pipefail
if [ "$#" -lt 2 ]; then
  sed -n '2,14p' "$0" >&2
  exit 2
fi
dir=$(cd "$1" && pwd)
k=$2
shift 2
case "$k" in ''|*[!0-9]*) echo "mc-slurm.sh: K = '$k' is not a whole number" >&2; exit 2 ;; esac
[ "$k" -ge 1 ] || { echo "mc-slurm.sh: K = $k: at least 1 shard" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
sms=${SMS_SIM:-}
if [ -z "$sms" ]; then
  if [ -x "$root/target/release/sms-sim" ]; then sms="$root/target/release/sms-sim"; else sms=$(command -v sms-sim); fi
fi
[ -x "$sms" ] || { echo "mc-slurm.sh: no sms-sim binary (set SMS_SIM)" >&2; exit 2; }

max=$(scontrol show config | awk -F= '/^MaxArraySize/ {gsub(/ /, "", $2); print $2}')
max=${max:-1001}
if [ "$k" -gt "$max" ]; then
  echo "mc-slurm.sh: K = $k shards, but this cluster's MaxArraySize is $max (array indices 0 to $((max - 1))): use fewer, larger shards" >&2
  exit 2
fi

# The shards that still have unfinished runs (exit status 1 while some are missing).
shards=$("$sms" mc status "$dir" --shards "$k" || true)
mkdir -p "$dir/slurm"
if [ -n "$shards" ]; then
  list=$(echo "$shards" | tr ' ' ',')
  cpus='${SLURM_CPUS_PER_TASK:-1}'
  array=$(sbatch --parsable --job-name=sms-mc --array="$list" \
    --output="$dir/slurm/shard-%a-%A.log" "$@" \
    --wrap "exec '$sms' mc run '$dir' --shard \${SLURM_ARRAY_TASK_ID}/$k --jobs $cpus")
  array=${array%%;*}
  echo "array $array"
  dep=(--dependency="afterany:$array")
else
  dep=()
fi
merge=$(sbatch --parsable --job-name=sms-mc-merge "${dep[@]}" \
  --output="$dir/slurm/merge-%j.log" "$@" --wrap "exec '$sms' mc merge '$dir'")
echo "merge ${merge%%;*}"
