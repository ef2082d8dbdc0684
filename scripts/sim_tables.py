#!/usr/bin/env python3
"""The closing-simulation tables of docs/physics.md ("Closing simulations").

    python3 scripts/sim_tables.py [--handopt target/release/handopt] comparison
    python3 scripts/sim_tables.py model
    python3 scripts/sim_tables.py lowest
    python3 scripts/sim_tables.py --design "article Table III" --grasp pinch model   # one row


comparison: the article's Table III/IV designs and handopt's two on the five
    grasps at 10 N and 20 N per tendon and at an equal stroke (--stroke M,
    default STROKE_M), two-phase protocol: Q_eps of the released grasp with
    its status, and the summed normal force of both phases.
model: the held closings' contact forces against the forces the compliant
    grasp model predicts for the same tendon forces at the same posture.
lowest: the lowest tendon force on a grid at which each design holds each
    object (two-phase closing, `held`).

Every judgement is `simulate`'s own (`held`, a phase's `in_place`, the
grasp's `mu`, a contact's `at_friction_limit`): this script re-derives none.
Standard library only; each table is printed as Markdown. CI runs it on one
design and one grasp (tests/scripts/run.sh).
"""

import argparse
import json
import math
import subprocess

HAND = "hands/anthropomorphic16.toml"
DESIGNS = [
    ("article Table III", "hands/designs/article_table3.toml"),
    ("article Table IV", "hands/designs/article_table4.toml"),
    ("handopt PGR design", "hands/designs/handopt_pgr.toml"),
    ("handopt torque design", "hands/designs/handopt_torque.toml"),
]
GRASPS = ["power", "cylindrical", "precision", "pinch", "oblique"]
GRID = [1, 1.5, 2, 3, 5, 7, 10, 15, 20, 30, 50]
# The comparison's equal stroke (m): the one that leaves the median design's
# tendons at about 10 N at rest (docs/physics.md, "The article's comparison").
STROKE_M = 0.0065


def simulate(handopt, design, effort, grasps=None):
    """`effort`: a tendon force in N, or ("stroke", metres)."""
    e = ["--stroke", str(effort[1])] if isinstance(effort, tuple) else ["--tendon-force", str(effort)]
    cmd = [handopt, "simulate", HAND, "--design", design, *e, "--json"]
    for g in grasps or []:
        cmd += ["--grasp", g]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return {r["grasp"]: r for r in json.loads(out)["results"]}


def fn_sum(phase):
    return sum(c["normal_force"] for c in phase["contacts"]) if phase else 0.0


def tensions(r):
    """Each tendon's tension at the end of the released grasp (or the closing)."""
    ph = r.get("release") or r.get("closing") or {}
    return ph.get("tendon_tension_n") or []


def comparison(handopt, designs, grasps, stroke):
    for effort in [10, 20, ("stroke", stroke)]:
        if isinstance(effort, tuple):
            head = f"At an equal stroke of {stroke * 1e3:g} mm per actuator (median tendon tension at rest in the last column)"
        else:
            head = f"At {effort} N per tendon"
        print(f"\n{head} (Q_eps of the released grasp; status; Σ fn held → released, N):\n")
        extra = " median tension N |" if isinstance(effort, tuple) else ""
        print("| design | " + " | ".join(grasps) + " | mean Q_eps | held |" + extra)
        print("|---|" + "---|" * len(grasps) + "---:|---:|" + ("---:|" if extra else ""))
        for name, d in designs:
            rs = simulate(handopt, d, effort, grasps)
            cells, qs, held = [], [], 0
            for g in grasps:
                r = rs[g]
                rel = r.get("release")
                q = r["q_eps"]
                qs.append(q)
                held += r["held"]
                verdict = "held" if r["held"] else r["status"].replace("_", " ")
                if r["status"] == "settled" and not r["held"]:
                    moved = rel["object_displacement_m"]
                    turn = rel["object_turn_rad"]
                    if rel["in_place"]:
                        verdict = "in place, no force closure"
                    elif moved > 2e-3:
                        verdict = f"moved {moved * 1e3:.0f} mm"
                    else:
                        verdict = f"turned {math.degrees(turn):.0f}°"
                cells.append(f"{q:.4f} ({verdict}; {fn_sum(r['closing']):.1f} → {fn_sum(rel):.1f})")
            row = f"| {name} | " + " | ".join(cells) + f" | {sum(qs) / len(qs):.4f} | {held}/{len(grasps)} |"
            if extra:
                t = sorted(x for g in grasps for x in tensions(rs[g]))
                row += f" {t[len(t) // 2]:.1f} |" if t else " |"
            print(row)


def model(handopt, designs, grasps):
    print("| design | grasp | contacts | Σ fn engine N | Σ fn model N | worst contact (engine vs model) | engine contacts at μ | model outside the cone |")
    print("|---|---|---:|---:|---:|---|---:|---:|")
    for name, d in designs:
        rs = simulate(handopt, d, 10, grasps)
        for g in grasps:
            c = rs[g]["closing"]
            fe = [x["normal_force"] for x in c["contacts"]]
            fm = c.get("model_normal_forces") or []
            tm = c.get("model_tangential_forces") or []
            mu = rs[g]["mu"]
            if not fe:
                print(f"| {name} | {g} | 0 | | | | |")
                continue
            worst = max(range(len(fe)), key=lambda i: abs(fm[i] - fe[i]))
            link = c["contacts"][worst]["link"]
            outside = sum(1 for n, t in zip(fm, tm) if n <= 0 or t > mu * n)
            at_mu = sum(1 for x in c["contacts"] if x["at_friction_limit"])
            print(
                f"| {name} | {g} | {len(fe)} | {sum(fe):.3f} | {sum(fm):.3f} | "
                f"{link}: {fe[worst]:.3f} vs {fm[worst]:.3f} | {at_mu} | {outside} |"
            )


def lowest(handopt, designs, grasps):
    print("| design | " + " | ".join(grasps) + " |")
    print("|---|" + "---:|" * len(grasps))
    for name, d in designs:
        first = {}
        for force in GRID:
            todo = [g for g in grasps if g not in first]
            if not todo:
                break
            rs = simulate(handopt, d, force, todo)
            for g in todo:
                if rs[g]["held"]:
                    first[g] = force
        cells = [f"{first[g]} N" if g in first else f"> {GRID[-1]} N" for g in grasps]
        print(f"| {name} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--handopt", default="target/release/handopt")
    ap.add_argument("--design", action="append", choices=[n for n, _ in DESIGNS], help="only this design (repeatable)")
    ap.add_argument("--grasp", action="append", choices=GRASPS, help="only this grasp (repeatable)")
    ap.add_argument("--stroke", type=float, default=STROKE_M, help="the comparison's equal stroke in m")
    ap.add_argument("table", choices=["comparison", "model", "lowest"])
    a = ap.parse_args()
    designs = [(n, d) for n, d in DESIGNS if not a.design or n in a.design]
    grasps = a.grasp or GRASPS
    if a.table == "comparison":
        comparison(a.handopt, designs, grasps, a.stroke)
    else:
        {"model": model, "lowest": lowest}[a.table](a.handopt, designs, grasps)


if __name__ == "__main__":
    main()
