#!/usr/bin/env python3
"""The closing-simulation tables of docs/physics.md ("Closing simulations").

    python3 scripts/sim_tables.py [--handopt target/release/handopt] comparison
    python3 scripts/sim_tables.py model
    python3 scripts/sim_tables.py lowest

comparison: the article's Table III/IV designs and handopt's two on the five
    grasps at 10 N and 20 N per tendon, two-phase protocol: Q_eps of the
    released grasp with its status, and the summed normal force of both phases.
model: the held closings' contact forces against the forces the compliant
    grasp model predicts for the same tendon forces at the same posture.
lowest: the lowest tendon force on a grid at which each design holds each
    object (two-phase closing, `held`).

Standard library only; each table is printed as Markdown.
"""

import argparse
import json
import subprocess

HAND = "hands/anthropomorphic16.toml"
DESIGNS = [
    ("article Table III", "hands/designs/article_table3.toml"),
    ("article Table IV", "hands/designs/article_table4.toml"),
    ("handopt PGR design", "hands/designs/handopt_pgr.toml"),
    ("handopt torque design", "hands/designs/handopt_torque.toml"),
]
GRASPS = ["power", "cylindrical", "precision", "pinch", "oblique"]
MU = 0.8  # the bundled hand's μ
GRID = [1, 1.5, 2, 3, 5, 7, 10, 15, 20, 30, 50]


def simulate(handopt, design, force, grasps=None):
    cmd = [handopt, "simulate", HAND, "--design", design, "--tendon-force", str(force), "--json"]
    for g in grasps or []:
        cmd += ["--grasp", g]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return {r["grasp"]: r for r in json.loads(out)["results"]}


def fn_sum(phase):
    return sum(c["normal_force"] for c in phase["contacts"]) if phase else 0.0


def comparison(handopt):
    for force in [10, 20]:
        print(f"\nAt {force} N per tendon (Q_eps of the released grasp; status; Σ fn held → released, N):\n")
        print("| design | " + " | ".join(GRASPS) + " | mean Q_eps | held |")
        print("|---|" + "---|" * len(GRASPS) + "---:|---:|")
        for name, d in DESIGNS:
            rs = simulate(handopt, d, force)
            cells, qs, held = [], [], 0
            for g in GRASPS:
                r = rs[g]
                rel = r.get("release")
                q = r["q_eps"]
                qs.append(q)
                held += r["held"]
                verdict = "held" if r["held"] else r["status"].replace("_", " ")
                if r["status"] == "settled" and not r["held"]:
                    moved = rel["object_displacement_m"]
                    in_place = moved <= 2e-3 and rel["object_turn_rad"] <= 0.0349
                    verdict = "in place, no force closure" if in_place else f"moved {moved * 1e3:.0f} mm"
                cells.append(f"{q:.4f} ({verdict}; {fn_sum(r['closing']):.1f} → {fn_sum(rel):.1f})")
            print(f"| {name} | " + " | ".join(cells) + f" | {sum(qs) / len(qs):.4f} | {held}/5 |")


def model(handopt):
    print("| design | grasp | contacts | Σ fn engine N | Σ fn model N | worst contact (engine vs model) | engine contacts at μ | model outside the cone |")
    print("|---|---|---:|---:|---:|---|---:|---:|")
    for name, d in DESIGNS:
        rs = simulate(handopt, d, 10)
        for g in GRASPS:
            c = rs[g]["closing"]
            fe = [x["normal_force"] for x in c["contacts"]]
            fm = c.get("model_normal_forces") or []
            tm = c.get("model_tangential_forces") or []
            mu = MU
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


def lowest(handopt):
    print("| design | " + " | ".join(GRASPS) + " |")
    print("|---|" + "---:|" * len(GRASPS))
    for name, d in DESIGNS:
        first = {}
        for force in GRID:
            todo = [g for g in GRASPS if g not in first]
            if not todo:
                break
            rs = simulate(handopt, d, force, todo)
            for g in todo:
                if rs[g]["held"]:
                    first[g] = force
        cells = [f"{first[g]} N" if g in first else f"> {GRID[-1]} N" for g in GRASPS]
        print(f"| {name} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--handopt", default="target/release/handopt")
    ap.add_argument("table", choices=["comparison", "model", "lowest"])
    a = ap.parse_args()
    {"comparison": comparison, "model": model, "lowest": lowest}[a.table](a.handopt)


if __name__ == "__main__":
    main()
