#!/usr/bin/env python3
"""Scale a scenario written for the 13.5 kg robot to another robot by dynamic
similarity: times x sqrt(lambda), velocities x sqrt(lambda), turning rates x
1/sqrt(lambda), impulses x mu sqrt(lambda) (the same velocity change per
sqrt(g h)), with lambda = h / h0 (standing CoM heights) and mu = m / m0.

  python3 scripts/robots/scale_scenario.py SCENARIO LAMBDA MU OUT [NAME] [--shift S]

--shift S moves every push S seconds later (before scaling): the same pushes
at other phases of the gait, for statistics over phases.

lambda and mu come from `capstep robot URDF --json` (com_height, mass) over
the builtin robot's (0.5553 m, 13.5 kg). Standard library only.
"""
import argparse
import math
import tomllib


def num(x):
    return f"{x:.4f}".rstrip("0").rstrip(".") if x != int(x) else f"{x:.1f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario")
    ap.add_argument("lam", type=float)
    ap.add_argument("mu", type=float)
    ap.add_argument("out")
    ap.add_argument("name", nargs="?")
    ap.add_argument("--shift", type=float, default=0.0)
    a = ap.parse_args()
    src, lam, mu, out = a.scenario, a.lam, a.mu, a.out
    name = a.name or out
    with open(src, "rb") as f:
        sc = tomllib.load(f)
    t = math.sqrt(lam)
    lines = [
        f"# Generated from {src} for {name} by scripts/robots/scale_scenario.py:",
        f"# lambda = h / h0 = {lam:.4f}, mass ratio {mu:.4f}; times and velocities x sqrt(lambda),",
        "# turning rates / sqrt(lambda), impulses x mass ratio x sqrt(lambda).",
        f'description = "{sc.get("description", "")} (scaled to {name})"',
        f"duration = {num(sc['duration'] * t)}",
    ]
    events = [(v["at"], "velocity", v) for v in sc.get("velocity", [])]
    events += [(p["at"] + a.shift, "push", p) for p in sc.get("push", [])]
    for at, kind, e in sorted(events, key=lambda x: x[0]):
        lines.append(f"[[{kind}]]")
        lines.append(f"at = {num(at * t)}")
        if kind == "velocity":
            vx, vy, vt = e["v"]
            lines.append(f"v = [{num(vx * t)}, {num(vy * t)}, {num(vt / t)}]")
        else:
            j = [c * mu * t for c in e["impulse"]]
            lines.append(f"impulse = [{', '.join(num(c) for c in j)}]")
            if "frame" in e:
                lines.append(f'frame = "{e["frame"]}"')
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
