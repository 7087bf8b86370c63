#!/usr/bin/env bash
# Processor in the loop on the emulated flight processors (flight-image/README.md, "Processor
# in the loop"): the two-task image on the Cortex-M7 (QEMU mps2-an500) and the Cortex-A53 (QEMU
# virt) closes the loop with the plant of a scenario, on the virtual time base (QEMU -icount,
# the plant in lock-step: the same figures on any host).
#
#     scripts/pil-targets.sh OUT [DURATION_S] [MIPS]
#
# For each target: a closed-loop run of DURATION_S (default 0.5) s at the modelled MIPS
# (default 500), checked against the in-process two-rate law (final error within 5 %) and for
# every state answered before its deadline; then a 1 s run at 1000 MIPS with every fault
# (link lost, corrupted states and commands, NaN and out-of-range states, failed gain solves, a
# reset), each checked. Writes OUT/<target>/{closed-loop,faults}/report.json; fails when a
# check fails.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: scripts/pil-targets.sh OUT [DURATION_S] [MIPS]}
DURATION=${2:-0.5}
MIPS=${3:-500}
SCENARIO=scenarios/paper_regulation.toml
mkdir -p "$OUT"

if ! command -v qemu-system-arm >/dev/null || ! command -v qemu-system-aarch64 >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-system-arm >/dev/null
fi
rustup target add thumbv7em-none-eabihf aarch64-unknown-none >/dev/null 2>&1

echo "== build the PIL image (both targets) and the harness"
for t in thumbv7em-none-eabihf aarch64-unknown-none; do
  cargo build -q --release -p flight-image --features bare-metal --bin flight-pil --target "$t"
done
cargo build -q --release -p flight-image --features host-tools --bin flight-pil-host
HOST=target/release/flight-pil-host

status=0
for pair in "cortex-m7 thumbv7em-none-eabihf" "cortex-a53 aarch64-unknown-none"; do
  set -- $pair
  elf=target/$2/release/flight-pil
  echo "== $1: closed loop, ${DURATION} s at ${MIPS} MIPS (virtual time)"
  "$HOST" run --target "$1" --elf "$elf" --scenario "$SCENARIO" --mips "$MIPS" \
    --duration "$DURATION" --out "$OUT/$1/closed-loop" || status=1
  echo "== $1: faults, 1 s at 1000 MIPS (virtual time)"
  "$HOST" run --target "$1" --elf "$elf" --scenario "$SCENARIO" --mips 1000 --duration 1.0 \
    --out "$OUT/$1/faults" \
    --fault link-lost@0.1:0.03 --fault corrupt-state@0.2:2 --fault corrupt-command@0.25:2 \
    --fault nan-state@0.3 --fault range-state@0.32 --fault fail-gain@0.4:0.15 \
    --fault reset@0.7 || status=1
done
exit $status
