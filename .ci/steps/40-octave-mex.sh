#!/usr/bin/env bash
# Octave MEX over the C interface (issue 26): build matlab/sms20_mex.mex from the controller's
# static library (matlab/sms20_glue.c + sms20_mex.c, mkoctfile --mex) and replay the first 100
# control periods of the paper's regulation, every command compared bit for bit with the one
# `sms-sim run` recorded (flight-image/fixtures/paper_regulation_head.csv).
# The exit status is the check: Octave may print a spurious message at exit().
# Wall time here: 13 s with Octave installed, under a load average of 13 (the library is
# already built by the workspace tests); a fresh machine adds the apt install of octave and
# liboctave-dev.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib.sh
ci_apt_install octave liboctave-dev
bash matlab/build_octave.sh
cd matlab
octave --no-gui --no-window-system --norc replay_regulation.m
