#!/usr/bin/env python3
"""Generate two more capstep robots at other scales, and check all three.

Writes model/robot_small.urdf ("capstep_small": 4 kg, standing CoM 0.30 m
above the soles, trunk 60 %, same joint and link names as model/robot.urdf)
and model/robot_large.urdf ("capstep_large": 40 kg, CoM 0.90 m, trunk 52 %,
"like many real robots": l_hip_z ... r_ankle_x / base_link names,
non-intersecting hip axes, massless l_sole/r_sole frames). Both keep the joint
layout, sign conventions and inertia formulas of model/robot.urdf; lengths are
robot.urdf's times a scale s solved for the CoM height in the standing pose
(hip_pitch -0.3, knee 0.6, ankle_pitch -0.3); efforts scale with mass x
length, velocities with sqrt(g / l).

Afterwards check() parses all three URDFs, finds the legs by their axis
sequence (not by name), runs forward kinematics in the standing pose and
prints mass, CoM height above the soles, leg lengths, foot box, sole
height and flatness. Standard library only. Rerun from the repository root:

  python3 scripts/robots/make_robots.py
"""
import math, os, textwrap
import xml.etree.ElementTree as ET

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
POSE = (-0.3, 0.6, -0.3)  # hip_pitch, knee, ankle_pitch of the standing pose
REF_MASS = 13.5           # model/robot.urdf
# Geometry of model/robot.urdf (scale 1), m.
BASE = dict(hip_spacing=0.11, thigh=0.28, shank=0.28, ankle_h=0.05, toe=0.02,
            foot=(0.20, 0.10, 0.03), trunk=(0.12, 0.22, 0.32),
            r_hip=0.03, r_thigh=0.035, r_shank=0.03, r_ankle=0.025)
# Reference limits per DoF (lower, upper, effort N m); velocity 7 rad/s.
LIMITS = [(-0.8, 0.8, 20), (-0.6, 0.6, 40), (-1.6, 0.8, 40),
          (0.0, 2.4, 40), (-1.2, 1.0, 30), (-0.6, 0.6, 30)]
AXES = ("0 0 1", "1 0 0", "0 1 0", "0 1 0", "0 1 0", "1 0 0")
MATS = ("dark", "dark", "grey", "grey", "dark", "grey")

SMALL = dict(name="capstep_small", file="robot_small.urdf", com_h=0.30,
             trunk_m=2.4, leg_m=(0.03, 0.03, 0.35, 0.25, 0.03, 0.11),
             sides=("left", "right"), trunk="trunk",
             joints="{p}_hip_yaw {p}_hip_roll {p}_hip_pitch {p}_knee {p}_ankle_pitch {p}_ankle_roll".split(),
             links="{p}_hip_yaw_link {p}_hip_roll_link {p}_thigh {p}_shank {p}_ankle_pitch_link {p}_foot".split(),
             roll_off=(0, 0, 0), pitch_off=(0, 0, 0), sole=None,
             special="""Same joint and link names, frames, chain, sign conventions and
  layout as model/robot.urdf (intersecting hip axes, trunk origin at the hip
  joint centres' midpoint); only the scale and the mass distribution differ
  (trunk 60 % instead of 57 %).""")
LARGE = dict(name="capstep_large", file="robot_large.urdf", com_h=0.90,
             trunk_m=20.8, leg_m=(0.4, 0.4, 4.2, 2.9, 0.3, 1.4),
             sides=("l", "r"), trunk="base_link",
             joints="{p}_hip_z {p}_hip_x {p}_hip_y {p}_knee_y {p}_ankle_y {p}_ankle_x".split(),
             links="{p}_hip_z_link {p}_hip_x_link {p}_hip_y_link {p}_knee_y_link {p}_ankle_y_link "
                   "{p}_foot_link".split(),
             roll_off=(0.01, 0, -0.02), pitch_off=(0, 0.005, 0), sole="{p}_sole",
             special="""Like many real robots: (1) names in another convention (l_/r_,
  joint + axis letter, trunk base_link): a loader must find the legs by their
  axis sequence z x y y y x. (2) Non-intersecting hip axes: hip roll (x) 0.01
  ahead of and 0.02 below hip yaw (z), hip pitch (y) 0.005 outward of hip roll
  (+y left, -y right); knee straight below hip pitch, ankle straight below
  knee, ankle axes intersecting; so the soles are at y = +-(spacing/2 + 0.005).
  (3) Massless sole frames l_sole / r_sole (fixed joints l_sole_joint /
  r_sole_joint) at the centre of the bottom face of each foot box. The trunk
  origin is still the midpoint of the two hip yaw joint origins.""")

def fmt(x):
    return "0" if round(x, 12) == 0 else f"{round(x, 12):.6g}"

def v3(t): return " ".join(fmt(c) for c in t)

def inertia(m, g):
    """Principal inertias about the centre of the solid ("sphere", r),
    ("cylinder", r, l) along z or ("box", a, b, c), as in robot.urdf."""
    if g[0] == "sphere":
        return (2 * m * g[1] ** 2 / 5,) * 3
    if g[0] == "cylinder":
        r, l = g[1:]
        return m * (3 * r * r + l * l) / 12, m * (3 * r * r + l * l) / 12, m * r * r / 2
    a, b, c = g[1:]
    return m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12

def geom_xml(g):
    return {"sphere": lambda: f'<sphere radius="{fmt(g[1])}"/>',
            "cylinder": lambda: f'<cylinder radius="{fmt(g[1])}" length="{fmt(g[2])}"/>',
            "box": lambda: f'<box size="{v3(g[1:])}"/>'}[g[0]]()

def link_xml(name, m, g, xyz, mat, collide, note):
    ixx, iyy, izz = inertia(m, g)
    o = f'<origin xyz="{v3(xyz)}" rpy="0 0 0"/>'
    out = [f"  <!-- {note} -->", f'  <link name="{name}">', "    <inertial>", f"      {o}",
           f'      <mass value="{fmt(m)}"/>',
           f'      <inertia ixx="{fmt(ixx)}" ixy="0" ixz="0" iyy="{fmt(iyy)}" iyz="0" izz="{fmt(izz)}"/>',
           "    </inertial>", "    <visual>", f"      {o}", f"      <geometry>{geom_xml(g)}</geometry>",
           f'      <material name="{mat}"/>', "    </visual>"]
    if collide:
        out += ["    <collision>", f"      {o}", f"      <geometry>{geom_xml(g)}</geometry>", "    </collision>"]
    return out + ["  </link>"]

def joint_xml(name, parent, child, xyz, note, axis=None, lim=None):
    out = [f"  <!-- {note} -->", f'  <joint name="{name}" type="{"revolute" if axis else "fixed"}">',
           f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
           f'    <origin xyz="{v3(xyz)}" rpy="0 0 0"/>']
    if axis:
        out += [f'    <axis xyz="{axis}"/>',
                '    <limit lower="%s" upper="%s" effort="%s" velocity="%s"/>' % tuple(map(fmt, lim))]
    return out + ["  </joint>"]

def build(spec, s, com_h=None):
    """URDF text of `spec` at scale s (lengths rounded to 0.1 mm)."""
    d = {k: round(v * s, 4) if isinstance(v, float) else tuple(round(c * s, 4) for c in v)
         for k, v in BASE.items()}
    M = spec["trunk_m"] + 2 * sum(spec["leg_m"])
    eff_k, vel = M / REF_MASS * s, round(7 / math.sqrt(s), 1)
    lim = [(lo, up, round(e * eff_k, 1) if e * eff_k < 10 else round(e * eff_k), vel)
           for lo, up, e in LIMITS]
    tb, (fx, fy, fz) = d["trunk"], d["foot"]
    tbox = v3(tb).replace(" ", " x ")
    body = link_xml(spec["trunk"], spec["trunk_m"], ("box",) + tb, (0, 0, tb[2] / 2), "blue", True,
                    f"trunk with head and arms (rigid): box {tbox}, its bottom at the hip yaw joint height")
    for p, sg in zip(spec["sides"], (1, -1)):
        side = "left" if sg > 0 else "right"
        J, K = ([t.format(p=p) for t in spec[k]] for k in ("joints", "links"))
        ro, po = ([o[0], sg * o[1], o[2]] for o in (spec["roll_off"], spec["pitch_off"]))
        origins = [(0, sg * d["hip_spacing"] / 2, 0), ro, po, (0, 0, -d["thigh"]), (0, 0, -d["shank"]), (0, 0, 0)]
        geoms = [("sphere", d["r_hip"]), ("sphere", d["r_hip"]), ("cylinder", d["r_thigh"], d["thigh"]),
                 ("cylinder", d["r_shank"], d["shank"]), ("sphere", d["r_ankle"]), ("box", fx, fy, fz)]
        centres = [(0, 0, 0), (0, 0, 0), (0, 0, -d["thigh"] / 2), (0, 0, -d["shank"] / 2), (0, 0, 0),
                   (d["toe"], 0, -(d["ankle_h"] - fz / 2))]
        jnotes = [f"{side} {n}" for n in ("hip yaw about z, at the hip yaw joint centre",
                  f"hip roll about x, at {v3(ro)} from hip yaw", f"hip pitch about y, at {v3(po)} from hip roll",
                  f"knee about y, {fmt(d['thigh'])} below hip pitch",
                  f"ankle pitch about y, {fmt(d['shank'])} below the knee",
                  "ankle roll about x, same centre as ankle pitch")]
        lnotes = [f"sphere r = {fmt(d['r_hip'])}"] * 2 + [
            f"cylinder r = {fmt(d['r_thigh'])}, l = {fmt(d['thigh'])} from hip pitch joint to knee",
            f"cylinder r = {fmt(d['r_shank'])}, l = {fmt(d['shank'])} from knee to ankle",
            f"sphere r = {fmt(d['r_ankle'])}", f"flat foot: box {fmt(fx)} x {fmt(fy)} x {fmt(fz)}, "
            f"sole {fmt(d['ankle_h'])} below the ankle, sole centre {fmt(d['toe'])} ahead of it"]
        parents = [spec["trunk"]] + K[:5]
        for i in range(6):
            body += joint_xml(J[i], parents[i], K[i], origins[i], jnotes[i], AXES[i], lim[i])
            body += link_xml(K[i], spec["leg_m"][i], geoms[i], centres[i], MATS[i], i in (2, 3, 5), lnotes[i])
        if spec["sole"]:
            sole = spec["sole"].format(p=p)
            body += joint_xml(sole + "_joint", K[5], sole, (d["toe"], 0, -d["ankle_h"]),
                              f"{side} sole frame: centre of the bottom face of the foot box, parallel to the foot")
            body += [f'  <link name="{sole}"/>']
    J0, K0 = ([t.format(p=spec["sides"][0]) for t in spec[k]] for k in ("joints", "links"))
    chain = " ->\n    ".join(f"{j} ({a}) -> {k}" for j, a, k in zip(J0, "zxyyyx", K0))
    masses = textwrap.fill(f"Mass distribution (kg): trunk with head and arms {fmt(spec['trunk_m'])} "
                           f"({100 * spec['trunk_m'] / M:.0f} %); per leg: " + ", ".join(
                               f"{k} {fmt(m)}" for k, m in zip(K0, spec["leg_m"]))
                           + f" ({fmt(sum(spec['leg_m']))} per leg). Total {fmt(M)}.", 78, subsequent_indent="  ")
    head = f"""<?xml version="1.0"?>
<!--
  {spec['name']}: {fmt(M)} kg, 12 leg DoF (6 per leg). GENERATED by
  scripts/robots/make_robots.py (python3 scripts/robots/make_robots.py); edit
  the script, not this file.

  model/robot.urdf scaled by s = {s:g} in every length (hip spacing, legs,
  foot, trunk box, link radii), with another mass distribution. Standing CoM
  {'?' if com_h is None else f'{com_h:.4f}'} m above the soles (forward kinematics, the script's check).

  Units SI. Frames: x forward, y left, z up. At q = 0 every link frame is
  parallel to the trunk frame ({spec['trunk']}), the legs hang straight down and
  the soles are flat. Trunk origin: midpoint of the two hip yaw joints, which
  are at y = +-{fmt(d['hip_spacing'] / 2)} (hip spacing {fmt(d['hip_spacing'])}).

  Chain of the left leg (right leg: prefix {spec['sides'][1]}_ instead of {spec['sides'][0]}_):
    {chain}
  Each DoF is its own revolute joint with a small link of real mass between.
  Thigh {fmt(d['thigh'])} (hip pitch joint to knee), shank {fmt(d['shank'])} (knee to ankle), ankle
  centre {fmt(d['ankle_h'])} above the sole; sole centre {fmt(d['toe'])} ahead of the ankle. Foot box
  {fmt(fx)} x {fmt(fy)} x {fmt(fz)}; trunk box {tbox}, its bottom at the hip yaw joints.

  {spec['special']}

  Sign conventions as model/robot.urdf (right-hand rule about the +x/+y/+z
  axes of the parent link, identical for both legs, NOT mirrored): hip pitch
  < 0 swings the thigh forward; knee > 0 bends the knee; ankle pitch < 0
  lifts the toes; hip roll > 0 moves the foot to the left; hip yaw > 0 turns
  the leg to the left. Standing pose: hip pitch -0.3, knee 0.6, ankle pitch
  -0.3 rad, all others 0 on both legs: trunk upright, soles flat.

  {masses}
  Limits: the angles of model/robot.urdf; efforts those of robot.urdf times
  (mass ratio x s) = {eff_k:.3f}; velocity 7 / sqrt(s) = {fmt(vel)} rad/s.
  Inertias are those of the solid primitive drawn as each link's visual, about
  its centre, in the link frame:
    box a x b x c (along x, y, z): Ixx = m(b^2+c^2)/12, Iyy = m(a^2+c^2)/12,
                                   Izz = m(a^2+b^2)/12
    cylinder radius r, length l along z: Ixx = Iyy = m(3r^2+l^2)/12,
                                         Izz = m r^2/2
    sphere radius r: I = 2 m r^2/5
-->
<robot name="{spec['name']}">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.35 0.8 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
"""
    assert "--" not in head[head.index("<!--") + 4:head.index("-->")]
    return head + "\n".join(body) + "\n</robot>\n"

# ---------------------------------------------------------------- checking

def vec(s): return [float(c) for c in s.split()]

def rot(axis, q):
    """Rotation by q about the unit vector `axis` (Rodrigues)."""
    n = math.sqrt(sum(a * a for a in axis))
    x, y, z = (a / n for a in axis)
    c, s = math.cos(q), math.sin(q)
    C = 1 - c
    return [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]

def mul(A, B): return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

def app(R, t, v): return [t[i] + sum(R[i][k] * v[k] for k in range(3)) for i in range(3)]  # t + R v

def check(root, label=None):
    """Standing-pose FK of a parsed URDF: returns the CoM height above the
    soles; asserts level, flat soles; prints a summary if label is given."""
    links, joints, kids = {}, {}, {}   # joints keyed by their child link
    for l in root.findall("link"):
        inr = l.find("inertial")
        box = [(vec(c.find("origin").get("xyz")), vec(c.find("geometry/box").get("size")))
               for c in l.findall("collision") if c.find("geometry/box") is not None]
        links[l.get("name")] = dict(m=float(inr.find("mass").get("value")) if inr is not None else 0.0,
                                    com=vec(inr.find("origin").get("xyz")) if inr is not None else [0, 0, 0],
                                    box=box[0] if box else None)
    for j in root.findall("joint"):
        o, a, c = j.find("origin"), j.find("axis"), j.find("child").get("link")
        joints[c] = dict(name=j.get("name"), type=j.get("type"), parent=j.find("parent").get("link"),
                         xyz=vec(o.get("xyz", "0 0 0")), rpy=vec(o.get("rpy", "0 0 0")),
                         axis=vec(a.get("xyz")) if a is not None else [1, 0, 0],
                         limit=getattr(j.find("limit"), "attrib", {}))
        kids.setdefault(joints[c]["parent"], []).append(c)
    base = next(l for l in links if l not in joints)
    legs = {}
    for c in kids[base]:   # a leg: the unbranched revolute chain from the trunk, axes z x y y y x
        chain = [c]
        while nxt := [k for k in kids.get(chain[-1], []) if joints[k]["type"] == "revolute"]:
            assert len(nxt) == 1, f"branching leg at {chain[-1]}"
            chain += nxt
        axes = "".join("xyz"[[abs(x) for x in joints[k]["axis"]].index(1.0)] for k in chain)
        assert axes == "zxyyyx" and all(max(joints[k]["axis"]) == 1.0 for k in chain), (label, axes)
        legs["left" if joints[c]["xyz"][1] > 0 else "right"] = chain
    assert sorted(legs) == ["left", "right"], legs
    q = {joints[ch[i]]["name"]: POSE[i - 2] for ch in legs.values() for i in (2, 3, 4)}
    T = {base: ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0])}

    def world(link):  # (R, t) of a link frame in the trunk frame (trunk upright)
        if link not in T:
            j = joints[link]
            R, t = world(j["parent"])
            r, p, y = j["rpy"]
            R1 = mul(R, mul(rot((0, 0, 1), y), mul(rot((0, 1, 0), p), rot((1, 0, 0), r))))
            if j["type"] in ("revolute", "continuous"):
                R1 = mul(R1, rot(j["axis"], q.get(j["name"], 0.0)))
            T[link] = (R1, app(R, t, j["xyz"]))
        return T[link]

    M = sum(l["m"] for l in links.values())
    com = [sum(l["m"] * app(*world(n), l["com"])[i] for n, l in links.items()) / M for i in range(3)]
    out = {}
    for side, ch in legs.items():
        (bo, bs), (R, t) = links[ch[-1]]["box"], world(ch[-1])
        sole = app(R, t, [bo[0], bo[1], bo[2] - bs[2] / 2])   # centre of the box's bottom face
        frames = [k for k in kids.get(ch[-1], []) if joints[k]["type"] == "fixed"]
        out[side] = dict(sole=sole, tilt=math.acos(min(1.0, R[2][2])), box=bs, frames=frames,
                         sole_err=max((math.dist(world(k)[1], sole) for k in frames), default=0),
                         thigh=math.dist(joints[ch[3]]["xyz"], [0, 0, 0]),
                         shank=math.dist(joints[ch[4]]["xyz"], [0, 0, 0]), hip=joints[ch[0]]["xyz"],
                         straight=all(joints[ch[k]]["xyz"][i] == 0 for k in (3, 4, 5) for i in (0, 1))
                         and joints[ch[5]]["xyz"][2] == 0, ankle_h=world(ch[4])[1][2] - sole[2])
        for k in ch:
            assert links[k]["m"] > 0 and joints[k]["rpy"] == [0, 0, 0], k
            assert all(a in joints[k]["limit"] for a in ("lower", "upper", "effort", "velocity")), k
    L, Rr = out["left"], out["right"]
    dz, tilt = L["sole"][2] - Rr["sole"][2], max(L["tilt"], Rr["tilt"])
    com_h = com[2] - (L["sole"][2] + Rr["sole"][2]) / 2
    mid = [(a + b) / 2 for a, b in zip(L["hip"], Rr["hip"])]
    assert abs(dz) < 1e-9 and tilt < 1e-9, "soles not level and flat"
    assert max(abs(c) for c in mid) < 1e-12, "trunk origin is not the hip yaw midpoint"
    if label:
        lim, mt = [joints[k]["limit"] for k in legs["left"]], links[base]["m"]
        print(f"{label}  (robot \"{root.get('name')}\", root link {base})\n"
              f"  total mass {M:.3f} kg, trunk {mt:g} kg ({100 * mt / M:.1f} %), {len(links)} links, "
              f"{sum(j['type'] == 'revolute' for j in joints.values())} revolute joints")
        for side, ch in legs.items():
            print(f"  {side:5s} leg by axes z x y y y x: {' '.join(joints[k]['name'] for k in ch)}")
        print(f"  hip spacing {L['hip'][1] - Rr['hip'][1]:.4f} m, trunk origin - hip yaw midpoint = {v3(mid)}\n"
              f"  thigh {L['thigh']:.4f} m, shank {L['shank']:.4f} m, knee/ankle straight below: "
              f"{L['straight'] and Rr['straight']}, ankle centre {L['ankle_h']:.4f} m above the sole\n"
              f"  foot box {' x '.join(f'{c:.4f}' for c in L['box'])} m\n"
              f"  standing pose: sole z left {L['sole'][2]:.5f} right {Rr['sole'][2]:.5f} (diff {dz:.1e}), "
              f"tilt {tilt:.1e} rad, sole y {L['sole'][1]:+.4f} / {Rr['sole'][1]:+.4f}\n"
              f"  whole-body CoM (trunk frame) {' '.join(f'{c:+.4f}' for c in com)}; "
              f"CoM HEIGHT ABOVE SOLES {com_h:.4f} m")
        if L["frames"]:
            print(f"  sole frames {L['frames'] + Rr['frames']}: distance to box bottom centre "
                  f"{max(L['sole_err'], Rr['sole_err']):.1e} m")
        print(f"  limits yaw..ankle_roll effort {' '.join(l['effort'] for l in lim)} N m, "
              f"velocity {lim[0]['velocity']} rad/s\n")
    return com_h

def main():
    model = os.path.join(ROOT, "model")
    written = []
    for spec in (SMALL, LARGE):
        h1, h2 = (check(ET.fromstring(build(spec, s))) for s in (1.0, 2.0))
        s = round(1 + (spec["com_h"] - h1) / (h2 - h1), 4)  # CoM height is affine in s
        text = build(spec, s, check(ET.fromstring(build(spec, s))))
        path = os.path.join(model, spec["file"])
        with open(path, "w") as f:
            f.write(text)
        written.append(path)
    for path in [os.path.join(model, "robot.urdf")] + written:
        h = check(ET.parse(path).getroot(), os.path.relpath(path, ROOT))
        if path.endswith("/robot.urdf"):
            assert abs(h - 0.555) < 0.002, f"robot.urdf CoM height {h}: FK is wrong"
    print("wrote", ", ".join(os.path.relpath(p, ROOT) for p in written))


if __name__ == "__main__":
    main()
