#!/usr/bin/env bash
# Regenerates plant-sim/vendor/ (the JavaScript that `sms-sim view` embeds in its pages) from the
# npm registry, pinned versions, and checks the packages' integrity against the pinned hashes:
#   three 0.187.0  -> three.bundle.min.js (the classes of three-entry.js and OrbitControls,
#                     tree-shaken and minified by esbuild into one IIFE, global THREE)
#   uplot 1.6.32   -> uPlot.iife.min.js, uPlot.min.css (as published)
# Needs Node.js and npm (not needed to build or test the project: the outputs are committed).
# Usage: scripts/vendor_js.sh            (writes plant-sim/vendor/, prints the SHA-256 sums)
set -euo pipefail
cd "$(dirname "$0")/.."
VENDOR=plant-sim/vendor
THREE=0.187.0
THREE_SRI='sha512-Qiu7R+Cmh8CstZsY1uJOSWnVlfo7ZtNLV7mF8Jltk3LB3AtDu9cRZlcnRKkAk8Y4z6KKw35z7Y7Urd7jWY8etA=='
UPLOT=1.6.32
UPLOT_SRI='sha512-KIMVnG68zvu5XXUbC4LQEPnhwOxBuLyW1AHtpm6IKTXImkbLgkMy+jabjLgSLMasNuGGzQm/ep3tOkyTxpiQIw=='
ESBUILD=0.28.2

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(
  cd "$work"
  npm init -y >/dev/null
  npm install --no-audit --no-fund --save-exact "three@$THREE" "uplot@$UPLOT" "esbuild@$ESBUILD" >/dev/null
  node -e '
    const lock = require("./package-lock.json").packages;
    const want = {"node_modules/three": process.argv[1], "node_modules/uplot": process.argv[2]};
    for (const [k, v] of Object.entries(want)) {
      if (lock[k].integrity !== v) { console.error(k + ": integrity " + lock[k].integrity + ", pinned " + v); process.exit(1); }
    }' "$THREE_SRI" "$UPLOT_SRI"
)
cp "$VENDOR/three-entry.js" "$work/entry.js"
"$work/node_modules/.bin/esbuild" "$work/entry.js" --bundle --minify --format=iife \
  --global-name=THREE --target=es2020 --legal-comments=eof --log-level=warning \
  --outfile="$VENDOR/three.bundle.min.js"
cp "$work/node_modules/three/LICENSE" "$VENDOR/three.LICENSE"
cp "$work/node_modules/uplot/dist/uPlot.iife.min.js" "$VENDOR/uPlot.iife.min.js"
cp "$work/node_modules/uplot/dist/uPlot.min.css" "$VENDOR/uPlot.min.css"
cp "$work/node_modules/uplot/LICENSE" "$VENDOR/uPlot.LICENSE"
(cd "$VENDOR" && sha256sum three.bundle.min.js uPlot.iife.min.js uPlot.min.css > SHA256SUMS && cat SHA256SUMS)
