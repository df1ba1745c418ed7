#!/usr/bin/env bash
# The log and live-view figures of BENCHMARKS.md ("Log and live view"), side
# by side in one run: today's binary against a baseline binary (the JSON
# logger of main at b2ac1bb), on the same scenario and machine.
#   - log bytes per sim second: the full paper-fig5 scenario in lockstep,
#     logged by each binary (zstd MCAP), and the messages dropped;
#   - `capstep bench --speed`: lockstep speed of the logged and the unlogged
#     pipeline against the bare simulator, the logger's CPU per cycle
#     (/proc of the logger over the logged runs: % of a core x wall / cycles);
#   - a killed logger: realtime run, SIGKILL to the logger at sim time 5 s,
#     the sim time of the last readable message against the sim time at the kill.
# Usage: scripts/log-bench.sh BASELINE_CAPSTEP [NEW_CAPSTEP] [REPEAT]
# Build the baseline from a checkout of that commit (never in this tree):
#   git archive b2ac1bb | tar -x -C /tmp/capstep-main && (cd /tmp/capstep-main && cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:?usage: scripts/log-bench.sh BASELINE_CAPSTEP [NEW_CAPSTEP] [REPEAT]}
new=${2:-${CARGO_TARGET_DIR:-target}/release/capstep}
repeat=${3:-3}
out=$(mktemp -d)
echo "log-bench: results in $out" >&2
# The baseline's launch file: today's, less the logger's params (the old
# logger knows none); and without the logger, for the baseline's unlogged
# speed (today's bench --speed measures both itself). Same scenario, rates
# and layer parameters.
# Beside launch.toml, so that its relative paths hold (/tmp-launch-*.toml is
# ignored by git).
basefile="tmp-launch-logbench-base-$$.toml"
nologfile="tmp-launch-logbench-nolog-$$.toml"
trap 'rm -f "$basefile" "$nologfile"' EXIT
grep -v -e '^\[process\.logger\.params\]' -e '^display_hz' launch.toml > "$basefile"
grep -v '^\[process\.logger\]' "$basefile" > "$nologfile"

for who in base new; do
  exe=$base; file="$basefile"
  [ $who = new ] && exe=$new && file=launch.toml
  "$exe" launch "$file" --lockstep --instance "logbench-$who-$$" \
    --log "$out/$who.mcap" --report "$out/$who-fig5.json" > "$out/$who-fig5.out" 2>&1
done
python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
for who in ["base", "new"]:
    r = json.load(open(f"{out}/{who}-fig5.json"))
    size = os.path.getsize(f"{out}/{who}.mcap")
    print(json.dumps({"binary": who, "scenario": "paper-fig5", "sim_s": r["sim_time"],
        "log_bytes": size, "bytes_per_sim_s": round(size / r["sim_time"]),
        "messages": r["log"]["messages"], "dropped": r["log"]["dropped"]}))
b = os.path.getsize(f"{out}/base.mcap"); n = os.path.getsize(f"{out}/new.mcap")
print(json.dumps({"log_size_new_over_base": round(n / b, 3)}))
PY

# Speed, alternating the two binaries.
for i in $(seq 1 "$repeat"); do
  "$base" bench --speed --json --repeat 1 "$basefile" > "$out/base-speed-$i.json" 2>/dev/null
  "$base" bench --speed --json --repeat 1 "$nologfile" > "$out/base-speed-nolog-$i.json" 2>/dev/null
  "$new" bench --speed --json --repeat 1 launch.toml > "$out/new-speed-$i.json" 2>/dev/null
done
python3 - "$out" "$repeat" <<'PY'
import json, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
def load(name):
    return [json.load(open(f"{out}/{name}-{i}.json")) for i in range(1, n + 1)]
base, nolog, new = load("base-speed"), load("base-speed-nolog"), load("new-speed")
def cpu_us(r):
    p = r["pipeline"]
    return r["cpu"].get("logger", 0) / 100 * p["wall_s"] / max(p["cycles"], 1) * 1e6
med = statistics.median
print(json.dumps({"binary": "base", "ratio_logged": [round(r["ratio"], 3) for r in base],
    "ratio_unlogged": [round(r["ratio"], 3) for r in nolog],
    "logged_vs_unlogged": round(med([r["pipeline"]["sim_speed"] for r in base]) / med([r["pipeline"]["sim_speed"] for r in nolog]), 3),
    "logger_cpu_us_per_cycle": [round(cpu_us(r), 1) for r in base],
    "logger_cpu_pct": [round(r["cpu"].get("logger", 0), 1) for r in base]}))
print(json.dumps({"binary": "new", "ratio_logged": [round(r["ratio"], 3) for r in new],
    "ratio_unlogged": [round(r["ratio_unlogged"], 3) for r in new],
    "logged_vs_unlogged": [round(r["logged_vs_unlogged"], 3) for r in new],
    "logger_cpu_us_per_cycle": [round(x, 1) for r in new for x in r["logger_cpu_us_per_cycle"]],
    "logger_cpu_pct": [round(r["cpu"].get("logger", 0), 1) for r in new],
    "log_bytes_per_sim_s_walk_on_spot": [round(x) for r in new for x in r["log_bytes_per_sim_s"]],
    "log_dropped": sum(r["log_dropped"] for r in new)}))
b = med([cpu_us(r) for r in base]); m = med([x for r in new for x in r["logger_cpu_us_per_cycle"]])
print(json.dumps({"logger_cpu_new_over_base": round(m / b, 3)}))
PY

# A killed logger, realtime (the new binary).
inst="logbench-kill-$$"
"$new" launch launch.toml --realtime --duration 8 --instance "$inst" --log "$out/killed.mcap" \
  --report "$out/killed.json" > "$out/killed.out" 2>&1 &
launcher=$!
until "$new" status --instance "$inst" --json 2>/dev/null | python3 -c 'import json,sys;sys.exit(0 if (json.load(sys.stdin)["sim"]["k"] or 0) >= 1000 else 1)' 2>/dev/null; do sleep 0.02; done
pid=$("$new" status --instance "$inst" --json | python3 -c "import json,sys;print([p['pid'] for p in json.load(sys.stdin)['processes'] if p['name']=='logger' and p['current']][0])")
kill -9 "$pid"
wait $launcher || true
"$new" replay "$out/killed.mcap" --verify estimator > /dev/null 2> "$out/killed.replay" || true
python3 - "$out" <<'PY'
import json, re, sys
out = sys.argv[1]
r = json.load(open(f"{out}/killed.json"))
note = open(f"{out}/killed.replay").read()
m = re.search(r"ends early at t = ([0-9.]+) s", note)
t_end = float(m.group(1)) if m else None
print(json.dumps({"killed_logger": "realtime, SIGKILL at cycle 1000 (5 s)",
    "sim_time_at_stop": r["sim_time"], "last_readable_t": t_end,
    "lost_s_at_most": round(r["sim_time"] - t_end, 3) if t_end is not None else None}))
PY
