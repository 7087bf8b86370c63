#!/usr/bin/env bash
# The processor-in-the-loop evidence of issue 24 on the virtual time base: the paper's
# regulation, 10 s closed loop, on both emulated targets at modelled instruction rates of 100,
# 250, 500 and 1000 MIPS (QEMU -icount shift=0: the control tick is MIPS x 10^3 instructions),
# each against the in-process two-rate law; the table in OUT/README.md.
#
#     scripts/pil-evidence.sh OUT [DURATION_S] [RATES]
#
# Deterministic: the same figures on any host, loaded or not (about 10 minutes here).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: scripts/pil-evidence.sh OUT [DURATION_S] [RATES]}
DURATION=${2:-10}
RATES=${3:-"100 250 500 1000"}
mkdir -p "$OUT"
for t in thumbv7em-none-eabihf aarch64-unknown-none; do
  cargo build -q --release -p flight-image --features bare-metal --bin flight-pil --target "$t"
done
cargo build -q --release -p flight-image --features host-tools --bin flight-pil-host
HOST=target/release/flight-pil-host
reports=()
for pair in "cortex-m7 thumbv7em-none-eabihf" "cortex-a53 aarch64-unknown-none"; do
  set -- $pair
  for mips in $RATES; do
    dir=$OUT/$1-$mips
    "$HOST" run --target "$1" --elf "target/$2/release/flight-pil" \
      --scenario scenarios/paper_regulation.toml --mips "$mips" --duration "$DURATION" \
      --out "$dir" | tee "$dir.txt" || true
    reports+=("$dir/report.json")
  done
done
"$HOST" table "${reports[@]}" | tee "$OUT/README.md"
