#!/usr/bin/env bash
# Instructions per control step and per stage, counted by callgrind (issue 16: every A/B of the
# step is measured by instruction counts, deterministic on a noisy, shared machine).
#
#     scripts/step_instructions.sh [--steps "300 600"] [OUT_DIR]
#
# Builds bench/src/bin/step_instructions.rs (release), runs it once per N under
# `valgrind --tool=callgrind`, collecting only inside `counted_steps` (the N control steps
# through the paper's regulation's first N recorded states, the first cold; the recording and
# set-up are not counted), and splits the step's inclusive instructions by stage
# (scripts/step_instructions.py). With two or more N, the difference of the largest and smallest
# run gives the warm steps alone: (I(N2) - I(N1)) / (N2 - N1).
# Writes OUT_DIR/step_instructions.{md,json} (default OUT_DIR: bench/results) and keeps the
# callgrind.out files in target/callgrind/ for callgrind_annotate --inclusive=yes.
set -euo pipefail
cd "$(dirname "$0")/.."

steps="300 600"
out=""
while [ $# -gt 0 ]; do
    case "$1" in
        --steps) steps="${2:?--steps needs a value, e.g. \"300 600\"}"; shift 2 ;;
        -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
        -*) echo "step_instructions.sh: unknown option $1" >&2; exit 2 ;;
        *) out="$1"; shift ;;
    esac
done
out="${out:-bench/results}"
for n in $steps; do
    case "$n" in
        ''|*[!0-9]*|0) echo "step_instructions.sh: --steps: '$n' is not a positive integer" >&2; exit 2 ;;
    esac
done
command -v valgrind >/dev/null || { echo "step_instructions.sh: valgrind is not installed" >&2; exit 1; }

cargo build --release -p bench --bin step_instructions
bin=target/release/step_instructions
cg=target/callgrind
mkdir -p "$cg"
args=()
for n in $steps; do
    f="$cg/callgrind.out.steps$n"
    echo "callgrind: $n steps -> $f" >&2
    valgrind --tool=callgrind --collect-atstart=no \
        --toggle-collect='step_instructions::counted_steps*' \
        --callgrind-out-file="$f" "$bin" --steps "$n" 2> "$f.log" || {
        echo "step_instructions.sh: valgrind failed, see $f.log" >&2; exit 1; }
    grep -h '^step_instructions' "$f.log" >&2 || true
    args+=("$n:$f")
done
python3 scripts/step_instructions.py "$out" "${args[@]}"
