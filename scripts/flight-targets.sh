#!/usr/bin/env bash
# The flight image on emulated flight computers: Cortex-M7 (QEMU mps2-an500) and Cortex-A53
# (QEMU virt), each running the paper's regulation through the C interface and compared with
# the host step by step (flight-image/README.md).
#
#     scripts/flight-targets.sh OUT [STEPS]
#
# Installs what it needs (Debian's qemu-system-arm, the rustup targets), checks that the M7
# build uses the double-precision FPU, builds and runs both images and writes
# OUT/cortex-m7.json, OUT/cortex-a53.json, OUT/x86-64.json (callgrind, when valgrind is
# installed) and OUT/README.md (the table). STEPS (default 100)
# states of `sms-sim run scenarios/paper_regulation.toml`: up to 100 come from the committed
# fixture, more from a fresh run (a few minutes). Fails on a command that differs from the
# host's by more than 1e-9 relative, or a differing mode.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:?usage: scripts/flight-targets.sh OUT [STEPS]}
STEPS=${2:-100}
mkdir -p "$OUT"

echo "== tools"
if ! command -v qemu-system-arm >/dev/null || ! command -v qemu-system-aarch64 >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq qemu-system-arm >/dev/null
fi
qemu-system-arm --version | head -1
rustup target add thumbv7em-none-eabihf aarch64-unknown-none
OBJDUMP=$(command -v llvm-objdump || ls /usr/lib/llvm-*/bin/llvm-objdump 2>/dev/null | tail -1 || true)

echo "== build (flags for each target in .cargo/config.toml)"
for t in thumbv7em-none-eabihf aarch64-unknown-none; do
  cargo build -q --release -p flight-image --features bare-metal --bin flight-replay --target "$t"
done
cargo build -q --release -p flight-image --features host-tools --bin flight-targets
M7=target/thumbv7em-none-eabihf/release/flight-replay
A53=target/aarch64-unknown-none/release/flight-replay

echo "== Cortex-M7: double-precision FPU in the generated code"
if [ -n "$OBJDUMP" ]; then
  "$OBJDUMP" -d --mcpu=cortex-m7 "$M7" > "$OUT/cortex-m7.dis"
  vmul=$(grep -c 'vmul\.f64' "$OUT/cortex-m7.dis" || true)
  soft=$(grep -cE 'bl\s.*<__aeabi_d(mul|add|sub|div)>' "$OUT/cortex-m7.dis" || true)
  rm -f "$OUT/cortex-m7.dis"
  echo "vmul.f64 instructions: $vmul; calls to __aeabi_dmul/dadd/dsub/ddiv: $soft"
  if [ "$vmul" -eq 0 ] || [ "$soft" -ne 0 ]; then
    echo "the M7 image computes f64 in software" >&2
    exit 1
  fi
else
  echo "llvm-objdump not found: FPU check skipped" >&2
fi

echo "== recorded states"
STATES=flight-image/fixtures/paper_regulation_head.csv
if [ "$STEPS" -gt 100 ]; then
  cargo run -q --release -p plant-sim --bin sms-sim -- run scenarios/paper_regulation.toml --out "$OUT/paper_regulation" >/dev/null
  STATES=$OUT/paper_regulation/trajectory.csv
fi

echo "== run and compare ($STEPS steps)"
status=0
for pair in "cortex-m7 $M7" "cortex-a53 $A53"; do
  set -- $pair
  target/release/flight-targets run --target "$1" --elf "$2" --states "$STATES" --steps "$STEPS" \
    --out "$OUT/$1.json" --work "$OUT/$1.work" || status=1
done
REPORTS=("$OUT/cortex-m7.json" "$OUT/cortex-a53.json")

# callgrind runs some 50 times slower than the CPU: at most the first 200 steps.
CG_STEPS=$((STEPS < 200 ? STEPS : 200))
echo "== x86-64 beside them: callgrind over the C program's first $CG_STEPS steps (when valgrind is installed)"
if command -v valgrind >/dev/null && command -v cc >/dev/null; then
  cargo build -q --release -p flight-image --lib
  CG=$OUT/x86-64.callgrind
  rm -rf "$CG" && mkdir -p "$CG"
  cc -std=c11 -O2 -I flight-image/include flight-image/c/paper_regulation.c \
    target/release/libflight_image.a -lm -lpthread -ldl -o "$CG/paper_regulation"
  head -n $((CG_STEPS + 1)) "$STATES" > "$CG/states.csv"
  (cd "$CG" && valgrind -q --tool=callgrind --collect-atstart=no --toggle-collect=sms20_step \
    --dump-after=sms20_step ./paper_regulation states.csv)
  target/release/flight-targets callgrind --dir "$CG" --out "$OUT/x86-64.json"
  rm -f "$CG"/callgrind.out.*
  REPORTS+=("$OUT/x86-64.json")
fi
target/release/flight-targets table "${REPORTS[@]}" > "$OUT/README.md"
cat "$OUT/README.md"
exit $status
