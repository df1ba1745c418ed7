#!/usr/bin/env bash
# paper-fig5's pushes at other phases of the gait: one fig5 grade turns on
# where in the step each push lands, so a single run is not a measure of
# push recovery (BENCHMARKS.md, "The paper's gait"). This runs paper-fig5 in
# lockstep with every push shifted by 0, STEP, 2 STEP, ... (N shifts, default
# 12 of 0.025 s: the 0.3 s step), scaled to the robot by dynamic similarity
# (scripts/robots/scale_scenario.py), two runs at a time, and counts the
# pushes recovered within the paper's claims (lateral in 1 step, sagittal in
# ≤ 4) and the URDF issue's (≤ 2, ≤ 6), and the falls; then the lateral
# pushes by the paper's criterion, the CoM's oscillation amplitude (the
# report's `amplitude_steps_to_recover`).
# Usage: [LAUNCH=file.toml] scripts/fig5-phases.sh [builtin|small|large] [N] [STEP]
set -euo pipefail
robot=${1:-builtin}; n=${2:-12}; step=${3:-0.025}
launch=$(realpath "${LAUNCH:-launch.toml}")
cd "$(dirname "$0")/.."
B=target/release/capstep
case $robot in
  builtin) urdf=model/robot.urdf ;;
  small) urdf=model/robot_small.urdf ;;
  large) urdf=model/robot_large.urdf ;;
  *) echo "fig5-phases: unknown robot $robot (builtin, small, large)" >&2; exit 2 ;;
esac
# lambda = h / h0 and mu = m / m0 from `capstep robot`, against the builtin robot.
read -r lam mu < <(python3 - "$($B robot "$urdf" --json)" "$($B robot model/robot.urdf --json)" <<'PY'
import json, sys
d, d0 = (json.loads(a) for a in sys.argv[1:3])
print(d["com_height"] / d0["com_height"], d["mass"] / d0["mass"])
PY
)
out=$(mktemp -d)
# The scenario key is overridden, but its path must still resolve.
sed -e "s|^scenario = \"scenarios/|scenario = \"$PWD/scenarios/|" "$launch" > "$out/launch.toml"
run() {
  local i=$1 shift_s
  shift_s=$(python3 -c "print($i * $step)")
  python3 scripts/robots/scale_scenario.py scenarios/paper-fig5.toml "$lam" "$mu" \
    "$out/fig5-$i.toml" "$robot" --shift "$shift_s"
  local args=()
  [ "$robot" != builtin ] && args=(--robot "$urdf")
  $B launch "$out/launch.toml" --lockstep "${args[@]}" --scenario "$out/fig5-$i.toml" \
    --instance "phases-$$-$i" --report "$out/report-$i.json" > "$out/launch-$i.log" 2>&1 || true
}
for i in $(seq 0 $((n - 1))); do
  run "$i" &
  if (( i % 2 == 1 )); then wait; fi
done
wait
python3 - "$out" "$n" "$step" "$robot" <<'PY'
import json, sys
out, n, step, robot = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
lat, sag, falls = [], [], 0
alat = []  # the paper's criterion for lateral pushes: the CoM's oscillation amplitude
side = {True: [], False: []}  # alat by the push's side: away from the stance foot, towards it
for i in range(n):
    try:
        r = json.load(open(f"{out}/report-{i}.json"))
    except (OSError, ValueError):
        print(f"shift {i * step:.2f} s: no report"); continue
    g = [p["steps_to_recover"] if p["recovered"] else None for p in r["pushes"]]
    lat += g[:3]; sag += g[3:6]; falls += bool(r["fell"])
    a = [p.get("amplitude_steps_to_recover") for p in r["pushes"]]
    alat += a[:3]
    # Which side each lateral push comes from: away from the stance foot
    # (towards the swing side, the capture step goes out) or towards it.
    for p, g_a in zip(r["pushes"][:3], a[:3]):
        nxt = next((f for f in r["footsteps"] if f["t"] > p["at"]), None)
        if nxt is not None:
            away = (p["impulse"][1] < 0) == (nxt["foot"] == 1)
            side[away].append(g_a)
    spot = r["gait"][0] if r["gait"] else None
    extra = ""
    if spot:
        extra = (f"  spot |z| {spot['zmp_abs_mean'][0]*1e3:.1f} / {spot['zmp_abs_mean'][1]*1e3:.1f} mm,"
                 f" step-time std {spot['step_time']['std']*1e3:.1f} ms" if spot["step_time"] else "")
    print(f"shift {i * step:.2f} s: {'FELL ' if r['fell'] else ''}"
          f"{['-' if x is None else x for x in g]}{extra}")
ok = lambda a, k: sum(1 for x in a if x is not None and x <= k)
print(f"{robot}, {n} shifts: lateral in 1 step {ok(lat, 1)} of {len(lat)}, in <= 2 {ok(lat, 2)};"
      f" sagittal in <= 4 {ok(sag, 4)} of {len(sag)}, in <= 6 {ok(sag, 6)}; falls {falls}")
print(f"{robot}, lateral by the paper's criterion (the CoM's apex back within 10 %): in 1 step"
      f" {ok(alat, 1)} of {len(alat)}, in <= 2 {ok(alat, 2)}")
print(f"{robot}, by the paper's criterion in 1 step: pushes away from the stance foot"
      f" {ok(side[True], 1)} of {len(side[True])}, towards it {ok(side[False], 1)} of {len(side[False])}")
print(f"reports: {out}")
PY
