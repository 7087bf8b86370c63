#!/usr/bin/env bash
# How long an `sms-sim view` page takes to open in headless Chromium (issue 27's target: under
# 2 s on the project's 2-core machine): opens PAGE N times (default 5), each in a fresh profile,
# and prints the page's own start-up stages (ms after navigation started, performance.now():
# script = the page's code starts, renderer = WebGL ready, scene, panel = charts built,
# first_frame = ready) with the load average before and after. A wall time: take it on a quiet
# machine and quote the load.
# Usage: scripts/view_open_time.sh out/paper_regulation/index.html [N]
set -euo pipefail
page=$(readlink -f "$1")
n=${2:-5}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for _ in $(seq "$n"); do
  rm -rf "$profile"/*
  chromium --headless --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
    --disable-background-networking --disable-component-update --disable-sync --no-first-run \
    --user-data-dir="$profile" --window-size=1280,800 \
    --dump-dom "file://$page" 2>/dev/null |
    grep -o 'data-timings="[^"]*"' | sed 's/&quot;//g; s/data-timings=//; s/"//g'
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
