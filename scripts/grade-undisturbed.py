#!/usr/bin/env python3
"""The report's recovery grade applied to a walk with no push.

Reads the run reports of `scripts/gait-seeds.sh` (its `reports:` directory)
and grades the undisturbed walk before the first push (0.8-3.8 s) with the
rule of `simulator/src/evaluate.rs`: a footstep is good when its vector is
within 10 % of its foot's mean and its step time within 10 % of its foot's
mean step time; from a footstep, the steps to "recover" are the footsteps
before the first pair of good ones. Seed 0 (noise-free) is left out.

Usage: scripts/grade-undisturbed.py REPORT_DIR
"""
import glob
import json
import math
import statistics
import sys

TOL, FROM, TO, AHEAD = 0.1, 0.8, 3.8, 5


def main(d):
    steps = good_time = good_vec = starts = one = four = 0
    spreads = []
    for path in glob.glob(f"{d}/report-*.json"):
        if path.endswith("report-0.json"):
            continue
        fs = [f for f in json.load(open(path))["footsteps"]
              if f["step_time"] is not None and FROM <= f["t"] < TO]
        if len(fs) < AHEAD + 2:
            continue
        spreads.append(statistics.pstdev(f["step_time"] for f in fs))
        ref = {}
        for foot in (0, 1):
            own = [f for f in fs if f["foot"] == foot]
            ref[foot] = [statistics.mean(f["step"][0] for f in own),
                         statistics.mean(f["step"][1] for f in own),
                         statistics.mean(f["step_time"] for f in own)]
        ok = []
        for f in fs:
            rx, ry, rt = ref[f["foot"]]
            vec = math.hypot(f["step"][0] - rx, f["step"][1] - ry) <= TOL * math.hypot(rx, ry)
            tim = abs(f["step_time"] - rt) <= TOL * rt
            steps += 1
            good_vec += vec
            good_time += tim
            ok.append(vec and tim)
        for i in range(len(ok) - AHEAD):
            first = next((j - i for j in range(i, len(ok) - 1) if ok[j] and ok[j + 1]), None)
            starts += 1
            one += first is not None and first <= 1
            four += first is not None and first <= 4
    if not steps:
        sys.exit(f"grade-undisturbed: no noisy reports with footsteps in {d}")
    print(f"{len(spreads)} runs, {steps} footsteps in {FROM}-{TO} s; "
          f"step-time spread median {1e3 * statistics.median(spreads):.1f} ms")
    print(f"within 10 %: vector {good_vec}, step time {good_time} of {steps}")
    print(f"with no push, 'recovered' in 1 step from {one} of {starts} footsteps "
          f"({100 * one / starts:.0f} %), in <= 4 from {four} ({100 * four / starts:.0f} %)")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
