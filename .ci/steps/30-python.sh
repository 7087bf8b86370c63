#!/usr/bin/env bash
# The Python package (issue 26): `pip install ./python` (maturin builds the native module in
# its own workspace, python/Cargo.toml) into a fresh virtual environment, then its pytest
# tests (python/tests: the paper's regulation through Python equals `sms-sim run`'s trajectory
# bit for bit, the two-task pair equals the two-rate law, named errors, numpy-plant closed
# loops, dynamics invariants, readers) and the Basilisk example's state-mapping test
# (examples/basilisk/test_state_mapping.py: no Basilisk needed; the Basilisk closed loop
# itself is a documented script, docs/basilisk.md, kept out of CI for its install time).
# Wall time here: 4 min 15 s under a load average of 13 (pip install 213 s, pytest 42 s; the
# build of the native module dominates: 223 s of CPU from a fresh clone, docs/python.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib.sh
venv="$CI_STATE_DIR/venv-python"
rm -rf "$venv"
python3 -m venv "$venv"
# shellcheck disable=SC1091
source "$venv/bin/activate"
ci_time "pip install ./python" pip install -q ./python numpy==2.4.6 pytest==9.2.0
# sms-sim for the bit-for-bit comparison: the one the workspace tests built (a `cargo build -p
# plant-sim` would build it again, for that package's own feature set: minutes, same numbers).
[ -x target/release/sms-sim ] || cargo build --release -q -p plant-sim --bin sms-sim
export SMS_SIM="$PWD/target/release/sms-sim"
python -m pytest -q -p no:cacheprovider python/tests examples/basilisk/test_state_mapping.py
