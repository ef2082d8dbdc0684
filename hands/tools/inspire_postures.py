#!/usr/bin/env python3
"""Pose the grasps of hands/inspire_rh56.toml on the Inspire RH56 URDF.

Pure Python (no numpy): forward kinematics from the URDF's own numbers, then
a grid search over the driven joints for
  * precision: thumb, index and middle tips on a sphere of radius R_BALL, each
    tip pressing toward the centre along its flexion direction;
  * pinch: thumb and index tips on opposite faces of a box of thickness
    PINCH_GAP, the box normal along both tips' flexion directions.
The contacts are the tip-link origins (point_m = [0, 0, 0]), so they lie on
the object exactly. Prints the [[grasps]] tables; run from the repository root:

    python3 hands/tools/inspire_postures.py
"""
import math
import xml.etree.ElementTree as ET

URDF = "hands/urdf/inspire_hand_right.urdf"
R_BALL = 0.025      # a 50 mm ball
PINCH_GAP = 0.016   # a 16 mm thick box


def mat(xyz, rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0]],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1]],
            [-sp, cp * sr, cp * cr, xyz[2]],
            [0, 0, 0, 1]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def rot(axis, q):
    x, y, z = axis
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    c, s, t = math.cos(q), math.sin(q), 1 - math.cos(q)
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0],
            [0, 0, 0, 1]]


def load():
    root = ET.parse(URDF).getroot()
    joints = {}
    for j in root.findall("joint"):
        o = j.find("origin")
        xyz = [float(v) for v in o.get("xyz").split()]
        rpy = [float(v) for v in o.get("rpy").split()]
        a = j.find("axis")
        m = j.find("mimic")
        joints[j.get("name")] = dict(
            parent=j.find("parent").get("link"), child=j.find("child").get("link"),
            origin=mat(xyz, rpy), axis=[float(v) for v in a.get("xyz").split()] if a is not None else None,
            mimic=(m.get("joint"), float(m.get("multiplier")), float(m.get("offset"))) if m is not None else None)
    return joints


JOINTS = load()
BY_CHILD = {j["child"]: (n, j) for n, j in JOINTS.items()}


def q_of(drivers, name):
    j = JOINTS[name]
    if j["mimic"]:
        d, k, off = j["mimic"]
        return k * q_of(drivers, d) + off
    return drivers.get(name, 0.0)


def frame(drivers, link):
    if link not in BY_CHILD:
        return [[1 if i == j else 0 for j in range(4)] for i in range(4)]
    name, j = BY_CHILD[link]
    m = mul(frame(drivers, j["parent"]), j["origin"])
    if j["axis"] is not None:
        m = mul(m, rot(j["axis"], q_of(drivers, name)))
    return m


def tip(drivers, link):
    f = frame(drivers, link)
    return [f[0][3], f[1][3], f[2][3]]


def sub(a, b): return [a[i] - b[i] for i in range(3)]
def add(a, b): return [a[i] + b[i] for i in range(3)]
def scale(a, s): return [x * s for x in a]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def norm(a): return math.sqrt(dot(a, a))
def unit(a): return scale(a, 1 / norm(a))


def flexion(drivers, link, driver):
    """Direction the tip moves when its finger's flexion driver closes."""
    h = 1e-5
    d2 = dict(drivers)
    d2[driver] += h
    return unit(sub(tip(d2, link), tip(drivers, link)))


def sphere_center(p, r):
    """The two centres of radius-r spheres through three points (or None)."""
    a, b = sub(p[1], p[0]), sub(p[2], p[0])
    n = cross(a, b)
    nn = dot(n, n)
    if nn < 1e-16:
        return None
    # Circumcentre in the plane of the points.
    c = add(p[0], scale(add(scale(cross(n, a), dot(b, b)), scale(cross(b, n), dot(a, a))), 1 / (2 * nn)))
    rc = norm(sub(p[0], c))
    if rc > r:
        return None
    h = math.sqrt(r * r - rc * rc)
    n = unit(n)
    return [add(c, scale(n, h)), add(c, scale(n, -h))]


TIPS = [("thumb_tip", "thumb_proximal_pitch_joint"), ("index_tip", "index_proximal_joint"),
        ("middle_tip", "middle_proximal_joint")]


def grid(lo, hi, n):
    return [lo + (hi - lo) * k / (n - 1) for k in range(n)]


def precision():
    best = None
    for yaw in grid(0.6, 1.308, 9):
        for pitch in grid(0.0, 0.6, 13):
            for f in grid(0.2, 1.4, 25):
                for m in (f - 0.1, f, f + 0.1):
                    d = dict(thumb_proximal_yaw_joint=yaw, thumb_proximal_pitch_joint=pitch,
                             index_proximal_joint=f, middle_proximal_joint=m)
                    if not 0 <= m <= 1.47:
                        continue
                    pts = [tip(d, l) for l, _ in TIPS]
                    cs = sphere_center(pts, R_BALL)
                    if cs is None:
                        continue
                    dirs = [flexion(d, l, dr) for l, dr in TIPS]
                    for c in cs:
                        cost = sum(1 - dot(unit(sub(c, p)), u) for p, u in zip(pts, dirs))
                        if best is None or cost < best[0]:
                            best = (cost, d, c)
    return best


def pinch():
    """Thumb on one face of a box, index and middle on the opposite face (two
    hard-finger contacts alone cannot resist a torque about the line joining
    them). The faces are placed through the tips exactly."""
    best = None
    for yaw in grid(0.6, 1.308, 15):
        for pitch in grid(0.0, 0.6, 13):
            for f in grid(0.2, 1.4, 25):
                for m in (f - 0.1, f, f + 0.1):
                    if not 0 <= m <= 1.47:
                        continue
                    d = dict(thumb_proximal_yaw_joint=yaw, thumb_proximal_pitch_joint=pitch,
                             index_proximal_joint=f, middle_proximal_joint=m)
                    pt, pi, pm = (tip(d, l) for l, _ in TIPS)
                    y = unit(sub(pi, pm))
                    mid = scale(add(pi, pm), 0.5)
                    v = sub(mid, pt)
                    n = sub(v, scale(y, dot(v, y)))
                    gap = norm(n)
                    if abs(gap - PINCH_GAP) > 0.002:
                        continue
                    n = unit(n)
                    lateral = norm(sub(v, scale(n, gap)))
                    dirs = [flexion(d, l, dr) for l, dr in TIPS]
                    cost = (1 - dot(dirs[0], n)) + (1 + dot(dirs[1], n)) + (1 + dot(dirs[2], n)) \
                        + 50 * lateral
                    if best is None or cost < best[0]:
                        best = (cost, d, pt, pi, pm, n, y, gap)
    return best


def fmt(v):
    return "[" + ", ".join(f"{x:.6f}" for x in v) + "]"


def posture(d):
    return "{ " + ", ".join(f"{k} = {v:.4f}" for k, v in sorted(d.items())) + " }"


if __name__ == "__main__":
    cost, d, c = precision()
    d.setdefault("middle_proximal_joint", 0.0)
    full = dict(ring_proximal_joint=0.0, pinky_proximal_joint=0.0, **d)
    print(f"# precision: cost {cost:.3f}")
    print(f"posture_rad = {posture(full)}")
    print(f'object = {{ kind = "sphere", center_m = {fmt(c)}, radius_m = {R_BALL} }}')
    cost, d, pt, pi, pm, x, y, gap = pinch()
    full = dict(ring_proximal_joint=0.0, pinky_proximal_joint=0.0, **d)
    center = scale(add(pt, scale(add(pi, pm), 0.5)), 0.5)
    half_y = max(0.015, norm(sub(pi, pm)) / 2 + 0.006)
    print(f"# pinch: cost {cost:.3f}, gap {gap * 1e3:.2f} mm")
    print(f"posture_rad = {posture(full)}")
    print(f'object = {{ kind = "box", center_m = {fmt(center)}, '
          f"half_extents_m = [{gap / 2:.6f}, {half_y:.6f}, 0.015], axes = [{fmt(x)}, {fmt(y)}] }}")
