#!/usr/bin/env bash
# CI step: `sms-sim view` pages in a real browser (issue 27). Checks the vendored scripts against
# their SHA-256 sums, installs Debian's chromium, then runs the browser tests, which the workspace
# tests skip (#[ignore]: they need the browser): the run and comparison pages
# (plant-sim/tests/view_browser.rs: no network request, "ready", every link and tool at the
# controller's FK at sampled frames, a screenshot with the robot where a pinhole camera puts it)
# and a rehearsal's page (shm-bridge/tests/view.rs: a 2 s rehearsal of the real pair, opened
# offline, its poses read back at sampled frames).
# The tests start Chromium themselves (test_support::chromium) and close it when they end; it
# also exits by itself when its DevTools pipe closes, so a killed test leaves no browser behind
# (checked: closing the pipe ends all of its processes), and this step starts nothing to stop.
# Wall time here (2 cores, shared, load ~9, 2026-12-24): chromium already installed, 49 s right
# after `cargo test --workspace --release` (nothing rebuilt); the install itself adds about a
# minute on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
source .ci/lib.sh

echo "== view: vendored JavaScript matches plant-sim/vendor/SHA256SUMS"
(cd plant-sim/vendor && sha256sum --check --strict SHA256SUMS)

ci_time "view: chromium install" ci_apt_install chromium
chromium --version

# --workspace, as .ci/run's test command: the same feature set, so nothing is rebuilt.
ci_time "view: browser tests" \
  cargo test --workspace --release --test view_browser --test view -- --ignored --nocapture
