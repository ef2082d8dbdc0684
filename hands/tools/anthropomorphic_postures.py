#!/usr/bin/env python3
"""Generate hands/anthropomorphic16.toml: the article's 16-joint hand and its
five grasps, with postures solved so that every listed contact lies on the
surface of its link (a capsule of the phalanx radius) touching the object.

Dev tool (needs numpy + scipy); the TOML it writes is committed and
`handopt hand validate` checks every contact gap. Run from the repository root:

    python3 hands/tools/anthropomorphic_postures.py > hands/anthropomorphic16.toml
"""
import math
import numpy as np
from scipy.optimize import least_squares

# ---------------------------------------------------------------- kinematics
# World: x across the palm (thumb side negative), y toward the fingertips,
# z out of the back of the hand; the palm surface is the plane z = PALM_Z and
# faces -z. Finger links lie along +y at q = 0 and flex toward -z.
PALM_Z = -0.012
FINGER_R = [[0, 0, -1], [1, 0, 0], [0, -1, 0]]  # columns: x=+y, y=-z, z=-x
FINGERS = {
    # name: (MCP position, link lengths proximal/middle/distal (m), link radii (m))
    "index": ((-0.026, 0.090, 0.0), (0.037, 0.030, 0.020), (0.0095, 0.0085, 0.0075)),
    "middle": ((-0.008, 0.093, 0.0), (0.040, 0.035, 0.021), (0.0095, 0.0085, 0.0075)),
    "ring": ((0.010, 0.089, 0.0), (0.037, 0.030, 0.020), (0.009, 0.008, 0.007)),
    "little": ((0.027, 0.080, 0.0), (0.027, 0.025, 0.018), (0.008, 0.0075, 0.007)),
}
# Thumb: a rotation joint about z0 (along the palm, tilted toward the index),
# then three flexion joints. At thumb_rot = 0 the thumb lies in the palm plane,
# pointing out laterally; at thumb_rot = -pi/2 it points palmar (-z) and
# flexes toward the fingers.
_z0 = np.array([0.25, 1.0, 0.0]); _z0 /= np.linalg.norm(_z0)
_x0 = np.array([-1.0, 0.25, 0.0]); _x0 /= np.linalg.norm(_x0)
_y0 = np.cross(_z0, _x0)
THUMB_BASE = np.column_stack([_x0, _y0, _z0])
THUMB_P = (-0.030, 0.030, -0.016)
THUMB_L = (0.040, 0.030, 0.024)
THUMB_RAD = (0.0105, 0.0095, 0.0085)

JOINTS = ["thumb_rot", "thumb_mcp", "thumb_pip", "thumb_dip"] + [
    f"{f}_{j}" for f in FINGERS for j in ("mcp", "pip", "dip")
]
LIMITS = {"thumb_rot": (-1.8, 0.3)}
for f in ["thumb"] + list(FINGERS):
    LIMITS[f + "_mcp"] = (-0.3, 1.6)
    LIMITS[f + "_pip"] = (-0.1, 1.9)
    LIMITS[f + "_dip"] = (-0.1, 1.5)


def dh(alpha, a, theta):
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, 0], [0, 0, 0, 1.0]])


def base(rot, p):
    t = np.eye(4); t[:3, :3] = rot; t[:3, 3] = p
    return t


def chains(q):
    """Joint origins per finger, link k from origin k to origin k+1 (link 0 of the thumb has zero length)."""
    out = {}
    t = base(THUMB_BASE, THUMB_P)
    rows = [(math.pi / 2, 0.0)] + [(0.0, l) for l in THUMB_L]
    frames = [t]
    for (al, a), qk in zip(rows, q[0:4]):
        t = t @ dh(al, a, qk); frames.append(t)
    out["thumb"] = frames
    k = 4
    for f, (p, lens, _) in FINGERS.items():
        t = base(np.array(FINGER_R, float), p)
        frames = [t]
        for l, qk in zip(lens, q[k:k + 3]):
            t = t @ dh(0.0, l, qk); frames.append(t)
        out[f] = frames
        k += 3
    return out


def link_of(joint):
    f, j = joint.split("_")
    idx = {"rot": 0, "mcp": 1, "pip": 2, "dip": 3}[j] if f == "thumb" else {"mcp": 0, "pip": 1, "dip": 2}[j]
    rad = THUMB_RAD[idx - 1] if f == "thumb" else FINGERS[f][2][idx]
    return f, idx, rad


# ---------------------------------------------------------------- objects
def sd_cylinder(p, c, a, r, length):
    d = p - c; t = d @ a; rad = d - t * a; rho = np.linalg.norm(rad)
    h = length / 2
    if abs(t) <= h:
        return rho - r
    return math.hypot(max(rho - r, 0.0), abs(t) - h)


def sd_sphere(p, c, r):
    return np.linalg.norm(p - c) - r


def sd_box(p, c, half, axes):
    l = axes.T @ (p - c); q = np.abs(l) - half
    return np.linalg.norm(np.maximum(q, 0)) + min(max(q.max(), -1e9), 0)


def axis_point(ch, f, idx, at):
    fr = ch[f]
    o0, o1 = fr[idx][:3, 3], fr[idx + 1][:3, 3]
    return o0 + at * (o1 - o0)


def solve(name, q0, free, contacts, sd, reg=0.05, faces=None, extra=None):
    """Posture (and contact positions along the links) with every listed contact
    tangent to the object, sd(axis point) = link radius, and no link inside it."""
    faces = {k: np.array(v, float) for k, v in (faces or {}).items()}
    q0 = np.array([q0[j] for j in JOINTS], float)
    idx = [JOINTS.index(j) for j in free]
    nc = len(contacts)
    lo = np.array([LIMITS[JOINTS[i]][0] for i in idx] + [0.05] * nc)
    hi = np.array([LIMITS[JOINTS[i]][1] for i in idx] + [0.95] * nc)
    x0 = np.concatenate([q0[idx], [at for _, at in contacts]])

    def unpack(x):
        q = q0.copy(); q[idx] = x[:len(idx)]
        return q, x[len(idx):]

    def res(x):
        q, ats = unpack(x)
        ch = chains(q)
        r = []
        for (joint, _), at in zip(contacts, ats):
            f, li, rad = link_of(joint)
            pt = axis_point(ch, f, li, at)
            r.append((sd(pt) - rad) * 100.0)
            if joint in faces:
                h = 1e-6
                g = np.array([(sd(pt + h * e) - sd(pt - h * e)) / (2 * h) for e in np.eye(3)])
                r.extend(0.5 * (g / np.linalg.norm(g) - faces[joint]))
        # No link may sink into the object: sampled capsule points keep sd ≥ radius.
        for f, fr in ch.items():
            rads = THUMB_RAD if f == "thumb" else FINGERS[f][2]
            first = 1 if f == "thumb" else 0
            for li in range(first, len(fr) - 1):
                rad = rads[li - first]
                for t in np.linspace(0.0, 1.0, 11):
                    pen = sd(axis_point(ch, f, li, t)) - rad
                    r.append(min(pen + 2e-4, 0.0) * 300.0)
        if extra is not None:
            pts = [axis_point(ch, *link_of(j)[:2], at) for (j, _), at in zip(contacts, ats)]
            r.extend(extra(pts))
        r.extend(reg * (x[:len(idx)] - q0[idx]))
        return np.array(r)

    sol = least_squares(res, x0, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    q, ats = unpack(sol.x)
    ch = chains(q)
    gaps = []
    for (joint, _), at in zip(contacts, ats):
        f, li, rad = link_of(joint)
        gaps.append(sd(axis_point(ch, f, li, at)) - rad)
    worst = max(abs(g) for g in gaps)
    import sys
    print(f"# {name}: worst gap {worst * 1e3:.4f} mm", file=sys.stderr)
    assert worst < 4e-4, (name, gaps)
    contacts[:] = [(j, float(round(a, 4))) for (j, _), a in zip(contacts, ats)]
    return {j: float(v) for j, v in zip(JOINTS, q)}


def nominal(**kw):
    q = {j: 0.0 for j in JOINTS}
    q.update(kw)
    return q


GRASPS = []

# 1. Power grasp: a 50 mm cylinder across the palm, held against it; four
# fingers wrap (proximal + distal phalanges), the thumb closes over it.
c_pow = np.array([0.0, 0.063, PALM_Z - 0.026]); a_pow = np.array([1.0, 0.0, 0.0])
sd_pow = lambda p: sd_cylinder(p, c_pow, a_pow, 0.026, 0.11)
cont = [("index_mcp", 0.6), ("index_dip", 0.5), ("middle_mcp", 0.6), ("middle_dip", 0.5),
        ("ring_pip", 0.5), ("little_pip", 0.5), ("thumb_pip", 0.6), ("thumb_dip", 0.5)]
q = solve("power", nominal(thumb_rot=-0.9, thumb_mcp=0.6, thumb_pip=0.5, thumb_dip=0.3,
                             index_mcp=0.9, index_pip=1.0, index_dip=0.7, middle_mcp=0.9, middle_pip=1.0, middle_dip=0.7,
                             ring_mcp=0.9, ring_pip=1.0, ring_dip=0.7, little_mcp=0.9, little_pip=1.0, little_dip=0.7),
          JOINTS, cont, sd_pow)
GRASPS.append(("power", "Power grasp of a 52 mm cylinder held against the palm: fingers wrap, thumb closes over (article Fig. 1a).",
               q, {"kind": "cylinder", "center_m": list(c_pow), "axis": list(a_pow), "radius_m": 0.026, "length_m": 0.11},
               cont, [(0.0, 0.063, PALM_Z)]))

# 2. Cylindrical grasp: a 36 mm cylinder held by the fingers away from the palm.
c_cyl = np.array([-0.004, 0.085, PALM_Z - 0.045]); a_cyl = np.array([1.0, 0.0, 0.0])
sd_cyl = lambda p: sd_cylinder(p, c_cyl, a_cyl, 0.018, 0.12)
cont = [("index_pip", 0.5), ("index_dip", 0.6), ("middle_pip", 0.5), ("middle_dip", 0.6),
        ("ring_dip", 0.6), ("thumb_pip", 0.5), ("thumb_dip", 0.6)]
q = solve("cylindrical", nominal(thumb_rot=-1.2, thumb_mcp=0.5, thumb_pip=0.4, thumb_dip=0.3,
                                   index_mcp=1.0, index_pip=1.1, index_dip=0.6, middle_mcp=1.0, middle_pip=1.1, middle_dip=0.6,
                                   ring_mcp=1.0, ring_pip=1.1, ring_dip=0.6, little_mcp=1.2, little_pip=1.2, little_dip=0.8),
          JOINTS, cont, sd_cyl)
GRASPS.append(("cylindrical", "Cylindrical grasp of a 36 mm cylinder held by the fingers and thumb away from the palm (article Fig. 1b).",
               q, {"kind": "cylinder", "center_m": list(c_cyl), "axis": list(a_cyl), "radius_m": 0.018, "length_m": 0.12}, cont, []))

# 3. Precision grasp: a 50 mm sphere between the thumb and three fingertips.
c_pre = np.array([-0.012, 0.130, -0.055]); r_pre = 0.025
sd_pre = lambda p: sd_sphere(p, c_pre, r_pre)
cont = [("thumb_dip", 0.75), ("index_dip", 0.75), ("middle_dip", 0.75), ("ring_dip", 0.75)]
q = solve("precision", nominal(thumb_rot=-1.3, thumb_mcp=0.4, thumb_pip=0.3, thumb_dip=0.2,
                                 index_mcp=0.6, index_pip=0.5, index_dip=0.3, middle_mcp=0.6, middle_pip=0.5, middle_dip=0.3,
                                 ring_mcp=0.6, ring_pip=0.5, ring_dip=0.3, little_mcp=0.8, little_pip=0.8, little_dip=0.5),
          JOINTS, cont, sd_pre)
GRASPS.append(("precision", "Precision grasp of a 50 mm sphere with the thumb and three fingertips (article Fig. 1c).",
               q, {"kind": "sphere", "center_m": list(c_pre), "radius_m": r_pre}, cont, []))

# 4. Pinch grasp: a 40 mm ball pinched by the thumb, index and middle pads.
c_pin = np.array([-0.014, 0.128, -0.052]); r_pin = 0.020
sd_pin = lambda p: sd_sphere(p, c_pin, r_pin)
cont = [("thumb_dip", 0.75), ("index_dip", 0.75), ("middle_dip", 0.75)]
q = solve("pinch", nominal(thumb_rot=-1.3, thumb_mcp=0.4, thumb_pip=0.3, thumb_dip=0.2,
                             index_mcp=0.6, index_pip=0.5, index_dip=0.3, middle_mcp=0.6, middle_pip=0.5, middle_dip=0.3,
                             ring_mcp=1.3, ring_pip=1.4, ring_dip=0.8, little_mcp=1.3, little_pip=1.4, little_dip=0.8),
          ["thumb_rot", "thumb_mcp", "thumb_pip", "thumb_dip", "index_mcp", "index_pip", "index_dip",
           "middle_mcp", "middle_pip", "middle_dip"], cont, sd_pin)
GRASPS.append(("pinch", "Three-finger pinch of a 40 mm ball by the thumb, index and middle pads, ring and little fingers folded (article Fig. 1d).",
               q, {"kind": "sphere", "center_m": list(c_pin), "radius_m": r_pin}, cont, []))

# 5. Oblique grasp: a 40 mm cylinder lying diagonally across the palm, on it.
# The axis stays parallel to the palm: tilted out of it (the first version,
# a_z = -0.25), the cylinder's surface came within 7 mm of the index MCP
# joint, inside its 9.5 mm link in every posture.
a_obl = np.array([1.0, -0.7, 0.0]); a_obl /= np.linalg.norm(a_obl)
c_obl = np.array([0.0, 0.060, PALM_Z - 0.020])
sd_obl = lambda p: sd_cylinder(p, c_obl, a_obl, 0.020, 0.14)
cont = [("index_pip", 0.5), ("index_dip", 0.6), ("middle_pip", 0.5), ("middle_dip", 0.5),
        ("ring_pip", 0.5), ("little_pip", 0.5), ("thumb_pip", 0.5), ("thumb_dip", 0.6)]
q = solve("oblique", nominal(thumb_rot=-1.0, thumb_mcp=0.6, thumb_pip=0.5, thumb_dip=0.3,
                               index_mcp=0.8, index_pip=1.1, index_dip=0.7, middle_mcp=0.9, middle_pip=1.1, middle_dip=0.7,
                               ring_mcp=1.0, ring_pip=1.1, ring_dip=0.7, little_mcp=1.1, little_pip=1.1, little_dip=0.7),
          JOINTS, cont, sd_obl)
GRASPS.append(("oblique", "Oblique grasp of a 40 mm cylinder lying diagonally across the palm, on it (article Fig. 1e).",
               q, {"kind": "cylinder", "center_m": list(c_obl), "axis": list(a_obl), "radius_m": 0.020, "length_m": 0.14},
               cont, [tuple(c_obl[:2]) + (PALM_Z,)]))


# ---------------------------------------------------------------- output
def f(x):
    return repr(round(float(x), 12))


def vec(v):
    return "[" + ", ".join(f(x) for x in v) + "]"


def mat4(t):
    return "[" + ", ".join(vec(r) for r in t) + "]"


out = []
w = out.append
w("# Generated by hands/tools/anthropomorphic_postures.py; edit the tool, not this file.")
w('schema = "handopt-hand/1"')
w('name = "anthropomorphic16"')
w('description = "The article\'s underactuated anthropomorphic hand: 16 joints (thumb rotation + MCP/PIP/DIP flexion of five digits), one flexion tendon per digit over its three joints, a thumb-rotation servo, torsional springs with pre-load angles on the 15 flexion joints."')
w('source = "Finger link lengths (index, middle, ring, little): SynGrasp paradigmatic hand DH tables (reference/hand_models.json), with distal phalanges lengthened to 18-21 mm; thumb 40/30/24 mm and phalanx radii 7-10.5 mm chosen to adult human proportions. Postures solved by hands/tools/anthropomorphic_postures.py. See hands/README.md."')
w("palm_outline_m = [" + ", ".join(vec(p) for p in [(-0.036, 0.0, PALM_Z), (0.036, 0.0, PALM_Z), (0.036, 0.082, PALM_Z), (-0.036, 0.094, PALM_Z)]) + "]")
w("")
w("# Design variables (step 1: 15 pulley radii and one spring stiffness; step 2: pre-loads).")
w("# The article's 0.05-0.10 N/mm spring bounds are read as a torsional stiffness of")
w("# 0.05-0.10 N·m/rad (hands/README.md explains the reading).")
w("[parameters]")
for d in ["thumb", "index", "middle", "ring", "little"]:
    for j in ("mcp", "pip", "dip"):
        w(f"r_{d[0]}{j}_m = 0.007")
w("k_spring_nm_per_rad = 0.075")
for d in ["thumb", "index", "middle", "ring", "little"]:
    for j in ("mcp", "pip", "dip"):
        w(f"theta0_{d[0]}{j}_rad = 0.0")
w("")
w("[defaults]")
w("mu = 0.8")
w("fmin_n = 1.0")
w("fmax_n = 30.0")
w("contact_normal_n_per_m = 1000.0")
w("contact_tangential_n_per_m = 1000.0")
w("contact_tolerance_m = 0.0005")
w("")

def joint_line(name, alpha, a, lo, hi, radius, spring):
    s = f'  {{ name = "{name}", alpha_rad = {f(alpha)}, a_m = {f(a)}, lower_rad = {f(lo)}, upper_rad = {f(hi)}, link_radius_m = {f(radius)}'
    if spring:
        d, j = name.split("_")
        s += f', spring_nm_per_rad = "k_spring_nm_per_rad", preload_rad = "theta0_{d[0]}{j}_rad"'
    return s + " },"

w("")
w("[[fingers]]")
w('name = "thumb"')
w("base_m = " + mat4(base(THUMB_BASE, THUMB_P)))
w("joints = [")
w(joint_line("thumb_rot", math.pi / 2, 0.0, *LIMITS["thumb_rot"], 0.0, False))
for j, l, r in zip(("mcp", "pip", "dip"), THUMB_L, THUMB_RAD):
    w(joint_line(f"thumb_{j}", 0.0, l, *LIMITS[f"thumb_{j}"], r, True))
w("]")
for fname, (p, lens, rads) in FINGERS.items():
    w("")
    w("[[fingers]]")
    w(f'name = "{fname}"')
    w("base_m = " + mat4(base(np.array(FINGER_R, float), p)))
    w("joints = [")
    for j, l, r in zip(("mcp", "pip", "dip"), lens, rads):
        w(joint_line(f"{fname}_{j}", 0.0, l, *LIMITS[f"{fname}_{j}"], r, True))
    w("]")
for d in ["thumb", "index", "middle", "ring", "little"]:
    w("")
    w("[[tendons]]")
    w(f'name = "{d}_flexor"')
    w("stiffness_n_per_m = 5000.0")
    w("radii_m = { " + ", ".join(f'{d}_{j} = "r_{d[0]}{j}_m"' for j in ("mcp", "pip", "dip")) + " }")
w("")
w("[[actuators]]")
w('name = "thumb_rotation"')
w('joint = "thumb_rot"')
w("stiffness_nm_per_rad = 2.0")
for name, desc, q, obj, cont, palm in GRASPS:
    w("")
    w("[[grasps]]")
    w(f'name = "{name}"')
    w(f'description = "{desc}"')
    w("posture_rad = { " + ", ".join(f"{j} = {f(q[j])}" for j in JOINTS) + " }")
    items = []
    for k, v in obj.items():
        items.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {vec(v) if isinstance(v, list) else f(v)}")
    w("object = { " + ", ".join(items) + " }")
    w("contacts = [")
    for pp in palm:
        w(f"  {{ palm_point_m = {vec(pp)} }},")
    for joint, at in cont:
        w(f'  {{ link = "{joint}", at = {f(at)} }},')
    w("]")
print("\n".join(out))
