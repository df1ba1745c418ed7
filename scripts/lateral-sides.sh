#!/usr/bin/env bash
# paper-fig5's 3 N·s lateral push timed by the gait (a `phase`-triggered
# [[push]], interfaces/src/scenario.rs) at N phases of a step on the spot,
# from the same side on each support foot: away from the stance foot (left
# support, pushed to the right: the capture step goes out) and towards it
# (right support). Unlike `fig5-phases.sh`, whose shifted pushes hit either
# side as the gait's phase drifts, every configuration gets the same pushes.
# Counts the pushes recovered in one step by the paper's criterion (the
# report's `amplitude_steps_to_recover`) per side, and the falls. Two runs at
# a time, lockstep.
# Usage: [LAUNCH=file.toml] scripts/lateral-sides.sh [N]
set -euo pipefail
n=${1:-12}
launch=$(realpath "${LAUNCH:-launch.toml}")
cd "$(dirname "$0")/.."
B=target/release/capstep
out=$(mktemp -d)
# The scenario key is overridden, but its path must still resolve.
sed -e "s|^scenario = \"scenarios/|scenario = \"$PWD/scenarios/|" "$launch" > "$out/launch.toml"
# The push to the right, 3 N·s, at phase $2 of the first step on support foot
# $3 after $1 s.
push() {
  printf '[[push]]\nat = %s\nimpulse = [0.0, -3.0, 0.0]\nframe = "heading"\nphase = %s\nsupport = "%s"\n' "$@"
}
run() {
  local i=$1 phase
  phase=$(python3 -c "print(round($i / $n, 4))")
  {
    printf 'description = "a lateral push away from and one towards the stance foot, at phase %s"\n' "$phase"
    printf 'duration = 10.0\n[[velocity]]\nat = 0.0\nv = [0.0, 0.0, 0.0]\n'
    push 3.0 "$phase" left   # away from the stance foot
    push 6.0 "$phase" right  # towards it
  } > "$out/sides-$i.toml"
  $B launch "$out/launch.toml" --lockstep --instance "sides-$$-$i" --scenario "$out/sides-$i.toml" \
    --report "$out/report-$i.json" > "$out/launch-$i.log" 2>&1 || true
}
for i in $(seq 0 $((n - 1))); do
  run "$i" &
  if (( i % 2 == 1 )); then wait; fi
done
wait
python3 - "$out" "$n" <<'PY'
import json, sys
out, n = sys.argv[1], int(sys.argv[2])
grades = {"away": [], "towards": []}
falls = 0
for i in range(n):
    try:
        r = json.load(open(f"{out}/report-{i}.json"))
    except (OSError, ValueError):
        print(f"phase {i}/{n}: no report"); continue
    falls += bool(r["fell"])
    for p, side in zip(r["pushes"][:2], ["away", "towards"]):
        grades[side].append(p.get("amplitude_steps_to_recover"))
ok = lambda a: sum(1 for x in a if x is not None and x <= 1)
show = lambda a: ", ".join("-" if x is None else str(x) for x in a)
for side, label in [("away", "away from the stance foot"), ("towards", "towards the stance foot")]:
    print(f"{label}, phases 0, 1/{n}, ...: {show(grades[side])}")
print(f"lateral in 1 step by the paper's criterion: away {ok(grades['away'])} of {len(grades['away'])},"
      f" towards {ok(grades['towards'])} of {len(grades['towards'])}; falls {falls}")
print(f"reports: {out}")
PY
