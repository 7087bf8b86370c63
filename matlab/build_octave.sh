#!/usr/bin/env bash
# Build the Octave MEX function sms20_mex.mex from the controller's static library:
#   matlab/build_octave.sh            (from anywhere; needs cargo, cc and mkoctfile)
# MATLAB: the same sources with `mex` (see sms20_mex.c); the S-function: see sfun_sms20.c.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
cargo build --release -q --manifest-path "$root/Cargo.toml" -p flight-image --lib
cd "$here"
mkoctfile --mex -I"$root/flight-image/include" sms20_mex.c sms20_glue.c \
  "$root/target/release/libflight_image.a" -lpthread -ldl -lm -o sms20_mex.mex
echo "built $here/sms20_mex.mex"
