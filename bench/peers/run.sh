#!/usr/bin/env bash
# One command, one run on this machine: times the project's stages and the peer implementations
# on the same problem and writes bench/peers/results.md (table: stage, ours, peer, ratio, with the
# machine) and bench/peers/results.json.
#
#     bench/peers/run.sh                 # full run (~2-3 min)
#     STEPS=2000 BUDGET_MS=300 PEER_BUDGET=0.3 bench/peers/run.sh   # quick smoke run
#
# Steps: pip install pin / scipy / slycot if missing (nothing else is installed); build the bench
# binaries; target/release/stage_times (ours, median of many repetitions, pinned core, at
# bench::state() and at the criterion bench's trajectory states; exports both problems to
# target/peers/problem*.json: state, A, B, Q, R, F, Acl, S and our K-, E, K, u); step_distribution (STEPS steps along
# the paper's regulation); stack_probe (memory budget); bench/peers/peers.py (Pinocchio, scipy,
# slycot and the scipy SDRE step, pinned to the same CPU; cross-check of u; the table). On an
# x86-64 machine with AVX2 the step distribution is also run from an x86-64-v3 build. Last,
# bench/peers/interleaved.py times our warm step and the scipy steps alternately in one run
# (A B A B: PAIRS pairs of blocks of BLOCK_MS each; default 21 and 300) and writes
# bench/peers/interleaved.json: the median of the per-pair ratios with its spread, the figure to
# compare runs by (the table's ratios come from blocks minutes apart).
set -euo pipefail
cd "$(dirname "$0")/../.."
started=$(date +%s)
PY=${PYTHON:-python3}

need() { # module, pip package, pip options
    if ! "$PY" -c "import $1" 2>/dev/null; then
        echo "installing $2 (pip)" >&2
        "$PY" -m pip install --quiet $3 "$2" || echo "warning: could not install $2" >&2
    fi
}
need numpy numpy ""
need scipy scipy ""
need pinocchio pin ""
need slycot slycot "--only-binary :all:"

# Peers on one core, like ours: no BLAS / OpenMP threads.
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

cargo build --release --quiet -p bench --bin stage_times --bin step_distribution --bin stack_probe --bin step_blocks
bin=target/release
$bin/stage_times --out target/peers/ours.json --export target/peers/problem.json \
    ${BUDGET_MS:+--budget-ms "$BUDGET_MS"} > /dev/null
$bin/step_distribution --steps "${STEPS:-100000}" --out bench/results/step_distribution.json
# The same step distribution from a build for these machines' instruction set (x86-64-v3: AVX2,
# 4-wide vectors instead of SSE2's 2) in its own target directory; the default build stays
# portable x86-64. Skipped on other architectures.
dist_v3=""
if [ "$(uname -m)" = x86_64 ] && grep -qw avx2 /proc/cpuinfo; then
    RUSTFLAGS="-C target-cpu=x86-64-v3" CARGO_TARGET_DIR=target/x86-64-v3 \
        cargo build --release --quiet -p bench --bin step_distribution
    target/x86-64-v3/release/step_distribution --steps "${STEPS:-100000}" \
        --out bench/results/step_distribution_x86-64-v3.json
    dist_v3="--distribution-v3 bench/results/step_distribution_x86-64-v3.json"
fi
$bin/stack_probe --out bench/results/memory.json > /dev/null
"$PY" bench/peers/peers.py --ours target/peers/ours.json --problem target/peers/problem.json \
    --distribution bench/results/step_distribution.json $dist_v3 --memory bench/results/memory.json \
    --out-md bench/peers/results.md --out-json bench/peers/results.json \
    --budget "${PEER_BUDGET:-1.5}" --started "$started"
core=$("$PY" -c "import json; print(json.load(open('target/peers/ours.json')).get('pinned_cpu') or 0)")
"$PY" bench/peers/interleaved.py --pairs "${PAIRS:-21}" --block-ms "${BLOCK_MS:-300}" --core "$core" \
    --problem target/peers/problem.json --out bench/peers/interleaved.json
echo "bench/peers/run.sh: $(( $(date +%s) - started )) s; wrote bench/peers/results.md, bench/peers/results.json, bench/peers/interleaved.json" >&2
