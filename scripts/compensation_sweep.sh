#!/usr/bin/env bash
# Issue 25, item 3 (evidence): the two-rate law with each gain-freshness compensation beside the
# uncompensated law, for the paper's regulation with F = 20 Q (scenarios/paper_regulation.toml)
# and F = 100 Q (scenarios/paper_regulation_f100.toml), P = L in PERIODS ticks (ms at 1 kHz).
# Each (scenario, compensation) is one `sms-sim gain-sweep` of a copy of the scenario with a
# `[controller.compensation]` table (and a two-rate schedule, which the sweep then sets per run);
# the per-tick law of each sweep is the reference. Writes out/compensation_sweep/<f>/<comp>/
# (gain_sweep.json, summaries) and out/compensation_sweep/table.md, the table of
# docs/gain_period.md's compensated rows (scripts/compensation_table.py), also printed.
# About 25 min on this 2-core machine under the team's load (12 sweeps of 7 runs of 10 s).
#
# Usage: scripts/compensation_sweep.sh [PERIODS]   (default 1,2,5,10,20,50)
set -euo pipefail
cd "$(dirname "$0")/.."

periods=${1:-1,2,5,10,20,50}
cargo build --release --quiet -p plant-sim --bin sms-sim
bin=target/release/sms-sim
out=out/compensation_sweep
mkdir -p "$out"

# name|TOML lines of [controller.compensation]
comps=(
  'none|'
  'solve_time|solve_time = "expected_use"'
  'state|state = "sdc_model"'
  'extrapolate|interpolation = "extrapolate"'
  'solve_time+extrapolate|solve_time = "expected_use"\ninterpolation = "extrapolate"'
  'all|solve_time = "expected_use"\nstate = "sdc_model"\ninterpolation = "extrapolate"'
)
for f in 20:scenarios/paper_regulation.toml 100:scenarios/paper_regulation_f100.toml; do
  tag=f${f%%:*}
  base=${f#*:}
  for c in "${comps[@]}"; do
    name=${c%%|*}
    table=${c#*|}
    dir=$out/$tag/$name
    mkdir -p "$dir"
    # The sweep overrides the schedule; the scenario must name one to carry a compensation.
    sed 's/^coriolis = /gain_period_ticks = 1\ncoriolis = /' "$base" > "$dir/scenario.toml"
    printf '\n[controller.compensation]\n%b\n' "$table" >> "$dir/scenario.toml"
    echo "== $tag $name" >&2
    "$bin" gain-sweep "$dir/scenario.toml" --periods "$periods" --zero-latency "" --out "$dir" > /dev/null
  done
done
python3 scripts/compensation_table.py "$out" > "$out/table.md"
cat "$out/table.md"
