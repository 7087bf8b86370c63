#!/usr/bin/env bash
# Processor in the loop (issue 24): the two-task flight image on the emulated Cortex-M7 and
# Cortex-A53 closes the loop with the plant for 0.5 s of virtual time against the in-process
# two-rate law, then flies every fault on each target (scripts/pil-targets.sh). Virtual time
# (QEMU -icount): the checks do not depend on the machine's speed or load. QEMU runs are its
# own children, stopped by the harness.
# Wall time on the 2-core development VM: 2 min 5 s with the images rebuilt (load about 8),
# 1 min 16 s with everything built (load about 6).
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib.sh
ci_apt_install qemu-system-arm
scripts/pil-targets.sh out/ci-pil 0.5 500
