#!/usr/bin/env python3
"""MuJoCo physics peer for capstep's rapier3d simulator.

Loads model/robot.urdf into MuJoCo, stands the robot on a plane with position
servos on its 12 leg joints ("held standing") and measures
  1. the cost of one physics step (per-step µs percentiles, sim s per wall s),
  2. the response to a push: the whole-body CoM displacement over a window
     after an impulse J on the trunk's CoM, and the momentum change it caused.

How it matches the rapier side (simulator/src/world.rs, sim.rs):
  * same URDF, 13.5 kg, floating trunk (an MJCF freejoint on the trunk body),
    no self-contacts (rapier: DISABLE_SELF_CONTACTS; here the robot's geoms
    have contype 1 / conaffinity 0, the floor 0 / 1), sliding friction 1.0;
  * standing pose, lowest sole corner at z = 0, trunk upright, at rest;
  * servo torque kp (q* - q) - kv q̇ clipped to the URDF `limit effort`
    (MuJoCo <position kp kv forcelimited forcerange>), physics at 1 kHz;
  * the push is the instantaneous velocity change Δq̇ = M⁻¹ Jₜᵀ J with Jₜ the
    trunk's linear Jacobian at its CoM, as Sim::kick does.
Modelling choices: integrator "implicitfast", which treats the servo's kv
implicitly (skipping saturated servos), as rapier's motor constraint is
implicit; explicit Euler with kv = 10 on the light foot and hip links is
unstable at 1 ms (a 3 N·s lateral push then topples the robot). Contacts at
MuJoCo's defaults: condim 3, solref "0.02 1", solimp "0.9 0.95 0.001 0.5 2",
friction "1 0.005 0.0001" (with condim 3 only the sliding 1.0 acts),
pyramidal cones, Newton solver. --solref stiffens the ground (rapier's is
stiff, contact_hz 500); MuJoCo clamps timeconst to >= 2 dt.
Keys beyond the benchmark schema: ngeom; standing {seconds, fell, tilt_deg, com,
foot_drift} (held phase: settle + timing, from the placed pose); push.foot_drift
(foot_drift: largest horizontal displacement of a sole centre, m).
"""
import argparse
import json
import math
import os
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

np = None  # numpy, imported with mujoco in main()

LEG = ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"]
POSE = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}
STANDING = {f"{s}_{n}": POSE.get(n, 0.0) for s in ("left", "right") for n in LEG}
COMPILER = ('<mujoco><compiler discardvisual="true" fusestatic="false" '
            'balanceinertia="true"/></mujoco>')


def floats(n, what):
    def parse(text):
        try:
            v = [float(x) for x in text.split(",")]
        except ValueError:
            v = []
        if len(v) != n or not all(map(math.isfinite, v)):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v
    return parse


def standing(text):
    """JSON joint name -> rad, merged over the default standing pose."""
    try:
        q = json.loads(text)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"bad JSON: {e}")
    if not isinstance(q, dict) or {type(v) for v in q.values()} - {int, float}:
        raise argparse.ArgumentTypeError("expected a JSON object joint name -> rad")
    if set(q) - set(STANDING):
        raise argparse.ArgumentTypeError(f"unknown joints {sorted(set(q) - set(STANDING))}")
    return {**STANDING, **{k: float(v) for k, v in q.items()}}


def build(mj, urdf_text, kp, kv, dt, solref):
    """URDF -> MJCF with a floating trunk, a floor and position servos."""
    robot = ET.fromstring(urdf_text)
    effort = {j.get("name"): float(j.find("limit").get("effort"))
              for j in robot.iter("joint") if j.find("limit") is not None}
    robot.insert(0, ET.fromstring(COMPILER))
    fixed = mj.MjModel.from_xml_string(ET.tostring(robot, encoding="unicode"))
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "robot.xml")
        mj.mj_saveLastXML(path, fixed)
        mjcf = ET.parse(path).getroot()
    mjcf.insert(0, ET.Element("option", timestep=str(dt), integrator="implicitfast"))
    mjcf.insert(1, ET.fromstring(f'<default><geom solref="{solref[0]} {solref[1]}"/></default>'))
    world = mjcf.find("worldbody")
    trunk = world.find("body")  # the URDF's root link
    trunk.insert(0, ET.Element("freejoint", name="root"))
    for g in trunk.iter("geom"):
        g.attrib.update(contype="1", conaffinity="0")
    world.insert(0, ET.Element("geom", name="floor", type="plane", size="0 0 1",
                               friction="1 0.005 0.0001", contype="0", conaffinity="1"))
    act = ET.SubElement(mjcf, "actuator")
    for name in STANDING:
        e = effort[name]
        ET.SubElement(act, "position", name=name, joint=name, kp=str(kp), kv=str(kv),
                      forcelimited="true", forcerange=f"{-e} {e}")
    return mj.MjModel.from_xml_string(ET.tostring(mjcf, encoding="unicode")), trunk.get("name")


class Peer:
    def __init__(self, mj, model, trunk, q):
        self.mj, self.m, self.d = mj, model, mj.MjData(model)
        self.trunk = model.body(trunk).id
        feet = [model.jnt_bodyid[model.joint(f"{s}_ankle_roll").id] for s in ("left", "right")]
        self.soles = [g for g in range(model.ngeom) if model.geom_bodyid[g] in feet
                      and model.geom_type[g] == mj.mjtGeom.mjGEOM_BOX]
        self.mass = float(sum(model.body_mass))
        for name, v in q.items():
            self.d.qpos[model.jnt_qposadr[model.joint(name).id]] = v
            self.d.ctrl[model.actuator(name).id] = v
        mj.mj_kinematics(model, self.d)
        self.d.qpos[2] -= min(c[2] for g in self.soles for c in self.corners(g))
        mj.mj_forward(model, self.d)  # lowest sole corner at z = 0, upright, at rest

    def corners(self, g):
        sx, sy, sz = self.m.geom_size[g]
        R, p = self.d.geom_xmat[g].reshape(3, 3), self.d.geom_xpos[g]
        return [p + R @ np.array([x, y, -sz]) for x in (-sx, sx) for y in (-sy, sy)]

    def refresh(self):
        """Kinematics and CoMs of the current qpos (mj_step leaves them one step old)."""
        self.mj.mj_kinematics(self.m, self.d)
        self.mj.mj_comPos(self.m, self.d)

    def com(self):
        return self.d.subtree_com[self.trunk].copy()

    def soles_xy(self):
        return [self.d.geom_xpos[g][:2].copy() for g in self.soles]

    def drift(self, since):
        return max(float(np.linalg.norm(p - p0)) for p, p0 in zip(self.soles_xy(), since))

    def fallen(self, com_height):
        """(trunk tilt, fell: tilt > 45° or CoM below half its standing height)."""
        tilt = math.acos(max(-1.0, min(1.0, self.d.xmat[self.trunk][8])))
        return tilt, bool(tilt > math.pi / 4 or self.com()[2] < 0.5 * com_height)

    def momentum(self):
        """Σ mᵢ vᵢ over all bodies, N·s in the world frame."""
        jacp, p = np.zeros((3, self.m.nv)), np.zeros(3)
        for b in range(1, self.m.nbody):
            self.mj.mj_jacBodyCom(self.m, self.d, jacp, None, b)
            p += self.m.body_mass[b] * (jacp @ self.d.qvel)
        return p

    def kick(self, J):
        """Δq̇ = M⁻¹ Jₜᵀ J at the current configuration."""
        M, jacp = np.zeros((self.m.nv, self.m.nv)), np.zeros((3, self.m.nv))
        self.mj.mj_fullM(self.m, self.d, M)
        self.mj.mj_jacBodyCom(self.m, self.d, jacp, None, self.trunk)
        self.d.qvel += np.linalg.solve(M, jacp.T @ np.asarray(J))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--kp", type=float, default=1500.0)
    ap.add_argument("--kv", type=float, default=10.0)
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--push", type=floats(3, "x,y,z in N·s"), default=[0.0, 3.0, 0.0])
    ap.add_argument("--push-window", type=float, default=0.5)
    ap.add_argument("--standing", type=standing, default=dict(STANDING))
    ap.add_argument("--solref", type=floats(2, "timeconst,dampratio"), default=[0.02, 1.0])
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if not os.path.isfile(a.urdf):
        ap.error(f"argument --urdf: no such file: {a.urdf}")
    if not (a.dt > 0 and a.settle >= 0 and a.steps > 0 and a.push_window > 0):
        ap.error("arguments --dt, --steps, --push-window must be > 0 and --settle >= 0")
    global np  # noqa: PLW0603
    try:
        import mujoco as mj
        import numpy as np
    except ImportError as e:
        print(f"{e}; install it: pip install -r scripts/physics-peer/requirements.txt",
              file=sys.stderr)
        sys.exit(3)
    try:
        with open(a.urdf) as f:
            model, trunk = build(mj, f.read(), a.kp, a.kv, a.dt, a.solref)
    except (ET.ParseError, ValueError, KeyError, AttributeError) as e:
        ap.error(f"argument --urdf: cannot build a MuJoCo model from {a.urdf}: {e}")

    peer = Peer(mj, model, trunk, a.standing)
    d, soles0 = peer.d, peer.soles_xy()
    mj.mj_step(model, d, nstep=round(a.settle / a.dt))
    settled = mj.MjData(model)
    mj.mj_copyData(settled, model, d)
    height = settled.subtree_com[peer.trunk][2]

    # Timing phase: held standing, each mj_step timed on its own.
    ns, clock = np.empty(a.steps), time.perf_counter_ns
    t0 = clock()
    for k in range(a.steps):
        s = clock()
        mj.mj_step(model, d)
        ns[k] = clock() - s
    wall, us = (clock() - t0) * 1e-9, ns * 1e-3
    peer.refresh()
    tilt, fell = peer.fallen(height)
    out = {"engine": "mujoco", "version": mj.__version__, "nv": int(model.nv),
           "ncon": int(d.ncon), "ngeom": int(model.ngeom),
           "step_us": {k: float(np.percentile(us, q)) for k, q in
                       (("p50", 50), ("p90", 90), ("p99", 99))} | {"mean": float(us.mean())},
           "speed": a.steps * a.dt / wall, "mass": peer.mass}
    held = {"seconds": a.settle + a.steps * a.dt, "fell": fell, "tilt_deg": math.degrees(tilt),
            "com": peer.com().tolist(), "foot_drift": peer.drift(soles0)}

    # Push phase from the settled state.
    mj.mj_copyData(d, model, settled)
    mj.mj_forward(model, d)
    com0, soles1, p0 = peer.com(), peer.soles_xy(), peer.momentum()
    peer.kick(a.push)
    dp = peer.momentum() - p0
    traj, fell, every = [[0.0] * 4], False, max(1, round(0.01 / a.dt))
    n = round(a.push_window / a.dt)
    for k in range(1, n + 1):
        mj.mj_step(model, d)
        if k % every == 0 or k == n:
            peer.refresh()
            fell |= peer.fallen(height)[1]
            traj.append([round(k * a.dt, 9), *(peer.com() - com0).tolist()])
    out["standing_com"], out["standing"] = com0.tolist(), held
    out["push"] = {"impulse": list(a.push), "momentum_change": dp.tolist(),
                   "window_s": a.push_window, "com_displacement": traj[-1][1:],
                   "trajectory": traj, "fell": fell, "foot_drift": peer.drift(soles1)}
    if a.json:
        print(json.dumps(out))
        return
    s, p, mm = out["step_us"], out["push"], lambda v: " ".join(f"{x * 1e3:.1f}" for x in v)
    print(f"mujoco {out['version']}: nv {out['nv']}, {out['ngeom']} geoms, {out['ncon']} "
          f"contacts, mass {out['mass']:.3f} kg, standing CoM {mm(out['standing_com'])} mm")
    print(f"step µs p50 {s['p50']:.1f} p90 {s['p90']:.1f} p99 {s['p99']:.1f} "
          f"mean {s['mean']:.1f}; speed {out['speed']:.1f} sim s / wall s")
    print(f"held {held['seconds']:.1f} s: fell {held['fell']}, tilt {held['tilt_deg']:.3f}°, "
          f"foot drift {held['foot_drift'] * 1e3:.3f} mm")
    print(f"push {p['impulse']} N·s: momentum change "
          + " ".join(f"{x:.4f}" for x in p["momentum_change"])
          + f" N·s; CoM displacement after {p['window_s']} s {mm(p['com_displacement'])} mm;"
          f" foot drift {p['foot_drift'] * 1e3:.2f} mm; fell {p['fell']}")


if __name__ == "__main__":
    main()
