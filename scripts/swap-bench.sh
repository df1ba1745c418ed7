#!/usr/bin/env bash
# 20 hot-swaps of the motion process during a walk with pushes
# (scenarios/swap-pushes.toml, extended to 120 s in lockstep, 60 s in
# realtime, its pushes repeated every 20 s), in lockstep or realtime:
# falls, missed cycles, and the joint-target jump at each swap against the
# largest of normal motion (tools/capstep/tests/swap_continuity.py, needs the Python
# `mcap` package). Usage: scripts/swap-bench.sh lockstep|realtime [SWAPS]
set -euo pipefail
mode=${1:-lockstep}; n=${2:-20}
cd "$(dirname "$0")/.."
B=target/release/capstep
inst="swapbench-$mode-$$"
out=$(mktemp -d)
dur=60; [ "$mode" = lockstep ] && dur=120
python3 - "$dur" > "$out/scenario.toml" <<'PY'
import re, sys
dur = float(sys.argv[1])
text = open("scenarios/swap-pushes.toml").read().replace("duration = 20.0", f"duration = {dur}")
pushes = re.findall(r"\[\[push\]\]\nat = ([0-9.]+)\nimpulse = (\[[^\]]*\])", text)
extra = ""
for rep in range(1, int(dur // 20)):
    for at, imp in pushes:
        extra += f"\n[[push]]\nat = {float(at) + 20 * rep}\nimpulse = {imp}\n"
print(text + extra)
PY
$B launch --"$mode" --instance "$inst" --scenario "$out/scenario.toml" \
  --log "$out/run.mcap" --report "$out/report.json" > "$out/launch.log" 2>&1 &
launcher=$!
until $B status --instance "$inst" --json 2>/dev/null | grep -q '"k":[1-9]'; do sleep 0.1; done
ok=0
for i in $(seq 1 "$n"); do
  if $B swap motion --instance "$inst" >> "$out/swaps.log" 2>&1; then ok=$((ok+1)); fi
  # about one step of walking between swaps
  cycle() { $B status --instance "$inst" --json 2>/dev/null | python3 -c 'import json,sys;print(json.load(sys.stdin)["sim"]["k"])' 2>/dev/null || echo -1; }
  k0=$(cycle); [ "$k0" -lt 0 ] && break
  while k=$(cycle); [ "$k" -ge 0 ] && [ "$k" -lt $((k0+40)) ]; do sleep 0.05; done
done
wait $launcher || true
python3 - "$out" "$mode" "$ok" <<'PY'
import json, subprocess, sys
out, mode, ok = sys.argv[1], sys.argv[2], int(sys.argv[3])
r = json.load(open(f"{out}/report.json"))
c = json.loads(subprocess.check_output(["python3", "tools/capstep/tests/swap_continuity.py", f"{out}/run.mcap"]))
at = [s["dq"] for s in c["swaps"]]
print(json.dumps({
    "mode": mode, "swaps_ok": ok, "report_swaps": r["swaps"], "fell": r["fell"],
    "cycles": r["cycles"], "missed_deadlines": r["missed_deadlines"],
    "duplicates": len(c["duplicates"]), "gaps": len(c["gaps"]),
    "dq_max_at_swap": max(at) if at else None, "dq_max_normal": c["dq_max_normal"],
    "shadowed_matched": [(s["shadowed"], s["matched"]) for s in r["swap_log"] if s["ok"]][:3],
    "swap_wall_s_max": max(s["wall_s"] for s in r["swap_log"]) if r["swap_log"] else None,
    "dir": out}))
PY
