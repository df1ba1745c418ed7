#!/usr/bin/env bash
# kill -9 each layer in turn during a walk with pushes
# (scenarios/swap-pushes.toml) with the shipped launch file (restart =
# "on-failure" for the three layers): does the robot stay up, and how many
# cycles were missed (realtime: missed deadlines; lockstep: none can be, the
# simulator waits). One run per layer.
# Usage: [LAYERS="motion balance"] [LAUNCH=other.toml] scripts/faults-bench.sh lockstep|realtime
set -euo pipefail
mode=${1:-realtime}
cd "$(dirname "$0")/.."
B=target/release/capstep
out=$(mktemp -d)
grep -v '^scenario = ' "${LAUNCH:-launch.toml}" > "$out/launch.toml"
for layer in ${LAYERS:-motion estimator balance}; do
  inst="faultbench-$mode-$layer-$$"
  $B launch "$out/launch.toml" --"$mode" --instance "$inst" --scenario scenarios/swap-pushes.toml \
    --log "$out/$layer.mcap" --report "$out/$layer.json" > "$out/$layer.log" 2>&1 &
  launcher=$!
  # Kill at sim time 5.0 s (walking on the spot, between pushes), 200 Hz.
  until $B status --instance "$inst" --json 2>/dev/null | python3 -c 'import json,sys;sys.exit(0 if (json.load(sys.stdin)["sim"]["k"] or 0) >= 1000 else 1)' 2>/dev/null; do sleep 0.02; done
  pid=$($B status --instance "$inst" --json | python3 -c "import json,sys;print([p['pid'] for p in json.load(sys.stdin)['processes'] if p['name']=='$layer' and p['current']][0])")
  kill -9 "$pid"
  wait $launcher || true
  python3 - "$out/$layer.json" "$layer" "$mode" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
x = r["restarts"][0] if r["restarts"] else {}
print(json.dumps({"mode": sys.argv[3], "killed": sys.argv[2], "outcome": r["outcome"],
    "fell": r["fell"], "fall_time": r.get("fall_time"), "cycles": r["cycles"],
    "missed_deadlines": r["missed_deadlines"], "missed_cycles": r.get("missed_cycles"),
    "restart_at": x.get("at"), "restart_cycle": x.get("cycle"),
    "cause": x.get("cause"), "downtime_s": x.get("downtime_s"),
    "log_dropped": (r.get("log") or {}).get("dropped")}))
PY
done
