#!/usr/bin/env bash
# The deadline evidence of the two-task law (issue 13, item 7): the paper's regulation over the
# two-process rig at 1 kHz for 10 s and 60 s, at 2 kHz, and with gain solves slowed to 5 and
# 20 ms (a slower flight computer rehearsed on this host). Every run keeps its whole output
# directory; OUT/evidence.md tables them from the typed hil-report.json files.
#   scripts/hil_evidence.sh OUT [RUN ...]     (runs: 1k10 1k60 2k10 slow5 slow20; default all)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: scripts/hil_evidence.sh OUT [RUN ...]}
shift || true
runs=("$@")
[ ${#runs[@]} -eq 0 ] && runs=(1k10 1k60 2k10 slow5 slow20)
cargo build --release -q -p shm-bridge
mkdir -p "$out"
scenario=scenarios/paper_regulation.toml
for r in "${runs[@]}"; do
  case $r in
    1k10)   args=() ;;
    1k60)   args=(--duration-s 60) ;;
    2k10)   args=(--rate-hz 2000) ;;
    slow5)  args=(--gain-min-ms 5) ;;
    slow20) args=(--gain-min-ms 20) ;;
    *) echo "unknown run $r" >&2; exit 2 ;;
  esac
  echo "== $r: sms-hil $scenario ${args[*]:-}"
  set +e
  target/release/sms-hil "$scenario" --out "$out/$r" "${args[@]}" > "$out/$r.log" 2>&1
  echo "exit status $?" >> "$out/$r.log"
  set -e
  tail -3 "$out/$r.log"
done
python3 - "$out" "${runs[@]}" <<'PY'
import json, subprocess, sys, os
out, runs = sys.argv[1], sys.argv[2:]
cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
cpu = next((l.split(":", 1)[1].strip() for l in cpu.splitlines() if l.startswith("Model name")), "?")
rows = []
for r in runs:
    p = os.path.join(out, r, "hil-report.json")
    if not os.path.exists(p):
        rows.append(f"| {r} | no report (see {r}.log) |" + " |" * 10)
        continue
    h = json.load(open(p))
    c = h["deadline_miss_causes"]
    cu = h.get("compute_us") or {}
    g = h.get("gain_task") or {}
    gs = g.get("gain_solve_us") or {}
    ga = g.get("gain_age_ticks") or {}
    tr = h.get("two_rate_reference") or {}
    fe = (h.get("final_error") or {}).get("max_abs_q_error", float("nan"))
    rows.append(
        f"| {r} | {h['rate_hz']:.0f} Hz, {h['ticks']} ticks | {h['deadline_misses']} "
        f"({c['compute_over_budget']} / {c['os_wakeup_lateness']} / {c['unexplained']}) "
        f"| {cu.get('p50', float('nan')):.1f} / {cu.get('p99', float('nan')):.1f} / {cu.get('p999', float('nan')):.1f} / {cu.get('max', float('nan')):.0f} "
        f"| {gs.get('p50', float('nan')):.0f} / {gs.get('p99', float('nan')):.0f} "
        f"| {ga.get('p50', float('nan')):.0f} / {ga.get('p99', float('nan')):.0f} / {g.get('gain_age_max_ticks', '-')} "
        f"| {g.get('gains_per_s', float('nan')):.0f} | {g.get('held_commands', '-')} / {g.get('fallback_commands', '-')} "
        f"| {fe:.4f} | {tr.get('reference_max_abs_q_error', float('nan')):.4f} ({100 * tr.get('relative_difference', float('nan')):+.1f} %) "
        f"| {'PASS' if h['pass'] else 'FAIL'} |")
table = "\n".join([
    f"CPU: {cpu} ({os.cpu_count()} CPUs); `scripts/hil_evidence.sh`, scenario `scenarios/paper_regulation.toml`.",
    "",
    "| run | ticks | misses (compute / OS wake-up / unexplained) | command compute us p50 / p99 / p99.9 / max | gain solve us p50 / p99 | gain age ticks p50 / p99 / max | gains/s | held / fallback commands | final max abs(q - q_ref) | in-process two-rate law (diff) | verdict |",
    "|---|---|---|---|---|---|---|---|---|---|---|",
] + rows)
open(os.path.join(out, "evidence.md"), "w").write(table + "\n")
print(table)
PY
