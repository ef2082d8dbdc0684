#!/usr/bin/env python3
"""Write hands/paradigmatic20.toml from SynGrasp's paradigmatic hand data.

Inputs: ../shared/reference/hand_models.json (DH tables, mm) and
santello_synergies.json (qm, S). Lengths are converted to metres; SynGrasp's
unit stiffnesses (Kc = I N/mm, Kq = I N·mm/rad, Kz = I N·mm) become
1000 N/m, 0.001 N·m/rad and 0.001 N·m. Run from the repository root:

    python3 hands/tools/paradigmatic_from_reference.py ../shared/reference > hands/paradigmatic20.toml
"""
import json, math, sys

ref = sys.argv[1] if len(sys.argv) > 1 else "../shared/reference"
hm = json.load(open(f"{ref}/hand_models.json"))["SGparadigmatic"]
syn = json.load(open(f"{ref}/santello_synergies.json"))
names = ["thumb", "index", "middle", "ring", "little"]
nz = 3

def num(x):
    r = repr(float(x))
    return r

out = []
w = out.append
w('schema = "handopt-hand/1"')
w('name = "paradigmatic20"')
w('description = "SynGrasp\'s paradigmatic 20-joint human-like hand (SGparadigmatic) with the first three Santello postural synergies, at the Santello mean posture qm."')
w('source = "DH tables: SynGrasp 2.2 SGparadigmatic (reference/hand_models.json, mm converted to m). Synergies and qm: SynGrasp utils/S_matrix.mat, utils/qm.mat (reference/santello_synergies.json). Stiffnesses: SynGrasp defaults Kc = I N/mm, Kq = I N·mm/rad, Kz = I N·mm."')
w("")
w("[defaults]")
w("mu = 0.8")
w("fmin_n = 1.0")
w("fmax_n = 30.0")
w("epsilon = 1e-3")
w("contact_normal_n_per_m = 1000.0")
w("contact_tangential_n_per_m = 1000.0")
w("pgr_ks_n_per_m = 1000.0")
for fi, f in enumerate(hm["fingers"]):
    w("")
    w("[[fingers]]")
    w(f'name = "{names[fi]}"')
    rows = []
    for i, r in enumerate(f["base"]):
        rr = list(r)
        if i < 3:
            rr[3] = rr[3] / 1000.0
        rows.append("[" + ", ".join(num(x) for x in rr) + "]")
    # last row stays [0,0,0,1]
    w("base_m = [" + ", ".join(rows) + "]")
    for ji, (al, a, th, d) in enumerate(f["DH_alpha_a_theta_d"]):
        w("[[fingers.joints]]")
        w(f'name = "{names[fi]}_{ji + 1}"')
        w(f"alpha_rad = {num(al)}")
        w(f"a_m = {num(a / 1000.0)}")
        if th:
            w(f"theta_offset_rad = {num(th)}")
        if d:
            w(f"d_m = {num(d / 1000.0)}")
        w(f"lower_rad = {num(-math.pi)}")
        w(f"upper_rad = {num(math.pi)}")
        w("stiffness_nm_per_rad = 0.001")
w("")
w("[synergies]")
w("# First three Santello synergies (rad per synergy unit), one row per joint.")
w("matrix = [")
for r in syn["S"]:
    w("  [" + ", ".join(num(x) for x in r[:nz]) + "],")
w("]")
w("stiffness = [" + ", ".join("[" + ", ".join("0.001" if i == j else "0.0" for j in range(nz)) + "]" for i in range(nz)) + "]")
qm = "[" + ", ".join(num(x) for x in syn["qm"]) + "]"
grasps = [
    ("tips3", "Thumb, index and middle fingertips (mid distal phalanx); reference case paradigmatic_3tips_syn3.", [0, 1, 2], None),
    ("tips4_load", "Four fingertips with a 3 N load along -z; reference case paradigmatic_4tips_syn4_load (which uses four synergies).", [0, 1, 2, 3], [0, 0, -3, 0, 0, 0]),
    ("tips5", "All five fingertips; reference case paradigmatic_5tips_syn3.", [0, 1, 2, 3, 4], None),
]
for name, desc, fingers, wrench in grasps:
    w("")
    w("[[grasps]]")
    w(f'name = "{name}"')
    w(f'description = "{desc}"')
    w(f"posture_rad = {qm}")
    w('object = { kind = "auto" }')
    w("contacts = [")
    for fi in fingers:
        w(f'  {{ link = "{names[fi]}_4", at = 0.5 }},')
    w("]")
    if wrench:
        w("params = { w = [" + ", ".join(num(x) for x in wrench) + "] }")
# Six contacts: five fingertips plus the index middle phalanx.
w("")
w("[[grasps]]")
w('name = "six"')
w('description = "Five fingertips plus the middle phalanx of the index (six contacts), for PGR scaling studies."')
w(f"posture_rad = {qm}")
w('object = { kind = "auto" }')
w("contacts = [")
for fi in range(5):
    w(f'  {{ link = "{names[fi]}_4", at = 0.5 }},')
w('  { link = "index_3", at = 0.5 },')
w("]")
print("\n".join(out))
