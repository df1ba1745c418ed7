#!/usr/bin/env bash
# The paper's claims over noise seeds (gait issue, target 3): paper-fig5 in
# lockstep with the shipped launch file and joint-angle noise q_std (default
# 0.0005 rad), seeds FIRST..LAST (default 0..36; seed 0 runs noise-free), two
# runs at a time. A run meets the claims when every 3 N·s lateral push is
# recovered in 1 step and every 6 N·s sagittal one in ≤ 4, with no fall; by
# the report's grade, then with the lateral pushes by the paper's criterion
# (the report's `amplitude_steps_to_recover`).
# Usage: [LAUNCH=file.toml] scripts/gait-seeds.sh [FIRST] [LAST] [Q_STD]
# (LAUNCH: another launch file, default ./launch.toml)
set -euo pipefail
first=${1:-0}; last=${2:-36}; q_std=${3:-0.0005}
launch=$(realpath "${LAUNCH:-launch.toml}")
cd "$(dirname "$0")/.."
B=target/release/capstep
out=$(mktemp -d)
run() {
  local seed=$1 q=$q_std
  [ "$seed" = 0 ] && q=0.0
  sed -e "s|^q_std = [^ ]*|q_std = $q|" -e "s|^seed = [^ ]*|seed = $seed|" \
    -e "s|^scenario = \"scenarios/|scenario = \"$PWD/scenarios/|" "$launch" > "$out/launch-$seed.toml"
  $B launch "$out/launch-$seed.toml" --lockstep --instance "seeds-$$-$seed" \
    --report "$out/report-$seed.json" > "$out/launch-$seed.log" 2>&1 || true
}
for seed in $(seq "$first" "$last"); do
  run "$seed" &
  if (( (seed - first) % 2 == 1 )); then wait; fi
done
wait
python3 - "$out" "$first" "$last" <<'PY'
import json, sys
out, first, last = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
meet = falls = lat = sag = n_lat = n_sag = 0
alat = ameet = 0  # lateral pushes by the paper's criterion, the CoM's oscillation amplitude
lines = []
for seed in range(first, last + 1):
    try:
        r = json.load(open(f"{out}/report-{seed}.json"))
    except (OSError, ValueError):
        lines.append(f"seed {seed}: no report"); continue
    grades = [p.get("steps_to_recover") for p in r["pushes"]]
    ok_l = [g is not None and g <= 1 for g in grades[:3]]
    ok_s = [g is not None and g <= 4 for g in grades[3:]]
    lat += sum(ok_l); sag += sum(ok_s); n_lat += len(ok_l); n_sag += len(ok_s)
    falls += bool(r["fell"])
    good = all(ok_l) and all(ok_s) and not r["fell"]
    meet += good
    ok_a = [g is not None and g <= 1 for g in (p.get("amplitude_steps_to_recover") for p in r["pushes"][:3])]
    alat += sum(ok_a)
    ameet += all(ok_a) and all(ok_s) and not r["fell"]
    lines.append(f"seed {seed}: {'FELL ' if r['fell'] else ''}{grades}{' meets' if good else ''}")
print("\n".join(lines))
n = last - first + 1
print(f"runs meeting every claim: {meet} of {n}; lateral in 1 step: {lat} of {n_lat}; "
      f"sagittal in <= 4: {sag} of {n_sag}; pushes meeting: {lat + sag} of {n_lat + n_sag}; falls: {falls}")
print(f"by the paper's criterion for the lateral pushes (the CoM's apex back within 10 %): "
      f"lateral in 1 step: {alat} of {n_lat}; pushes meeting: {alat + sag} of {n_lat + n_sag}; "
      f"runs meeting every claim: {ameet} of {n}")
print(f"reports: {out}")
PY
