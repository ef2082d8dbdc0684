#!/usr/bin/env python3
"""Beside the MuJoCo rerun's verdicts (docs/physics.md, "The decisive
study"): how often each engine's release rests, how many MuJoCo closings
locked a contact, whether the two engines rank the same designs alike,
the spring stiffness of the grasps that rest and that do not, and the rows
without the locked closings (for a second `physics-stats` run).

    python3 scripts/results/decisive_study_mujoco/engines.py \
        scripts/results/decisive_study scripts/results/decisive_study_mujoco

Descriptive, not a verdict: the rank agreement is Spearman's ρ of the two
engines' mean resistances over the designs of the plan both ran (the
step-2 arm, same effort), with a 95 % bootstrap interval resampling
designs (2000 resamples, seed 1). Writes, per sample,
seedS/merged/rows_without_locked.csv. Standard library only.
"""

import csv
import json
import random
import sys
from pathlib import Path

GRASPS = ["power", "cylindrical", "precision", "pinch", "oblique"]
PAIRS = [("rapier_force", "mujoco_force"), ("rapier_stroke", "mujoco_stroke")]


def ranks(x):
    order = sorted(range(len(x)), key=lambda i: x[i])
    r = [0.0] * len(x)
    i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and x[order[j + 1]] == x[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return r


def spearman(a, b):
    ra, rb = ranks(a), ranks(b)
    n = len(a)
    ma, mb = sum(ra) / n, sum(rb) / n
    cov = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    va = sum((x - ma) ** 2 for x in ra)
    vb = sum((y - mb) ** 2 for y in rb)
    return None if va == 0 or vb == 0 else cov / (va * vb) ** 0.5


def interval(a, b, rng, n=2000):
    idx = range(len(a))
    rs = []
    for _ in range(n):
        s = [rng.choice(idx) for _ in idx]
        r = spearman([a[i] for i in s], [b[i] for i in s])
        if r is not None:
            rs.append(r)
    rs.sort()
    return rs[int(0.025 * len(rs))], rs[int(0.975 * len(rs)) - 1]


def locked_rows(rows_json):
    """(design label, arm, condition, grasp) of every locked closing."""
    out = set()
    for d in json.load(open(rows_json))["designs"]:
        for arm, a in d["arms"].items():
            for cond, per in a["physics"].items():
                for g, r in per.items():
                    if r.get("locked"):
                        out.add((d["label"], arm, cond, g))
    return out


def main(study, rerun):
    rng = random.Random(1)
    for seed in ["seed1", "seed2"]:
        old = list(csv.DictReader(open(Path(study) / seed / "merged" / "rows.csv")))
        new_path = Path(rerun) / seed / "merged"
        new = list(csv.DictReader(open(new_path / "rows.csv")))
        locked = locked_rows(new_path / "rows.json")
        print(f"## {seed}\n")
        print("| condition | grasp | rested | locked closings |")
        print("|---|---|---:|---:|")
        for rows, conds in [(old, ["rapier_force", "rapier_stroke", "mujoco_force", "mujoco_stroke"]), (new, ["mujoco_force", "mujoco_stroke"])]:
            tag = "" if rows is old else " (rerun)"
            for c in conds:
                for g in GRASPS:
                    mine = [r for r in rows if r["condition"] == c and r["grasp"] == g and r["arm"] == "step2"]
                    rested = sum(r["rested"] == "true" for r in mine)
                    lk = sum((r["design"], r["arm"], c, g) in locked for r in mine) if rows is new else ""
                    print(f"| {c}{tag} | {g} | {rested} of {len(mine)} | {lk} |")
        print("\n| rapier | MuJoCo (rerun) | grasp | designs | ρ of the mean resistances | 95 % interval |")
        print("|---|---|---|---:|---:|---|")
        for ra, mj in PAIRS:
            for g in GRASPS:
                a = {r["design"]: float(r["resist_mean"]) for r in old if r["condition"] == ra and r["grasp"] == g and r["arm"] == "step2"}
                b = {r["design"]: float(r["resist_mean"]) for r in new if r["condition"] == mj and r["grasp"] == g and r["arm"] == "step2"}
                both = sorted(set(a) & set(b))
                x, y = [a[d] for d in both], [b[d] for d in both]
                r = spearman(x, y)
                if r is None:
                    print(f"| {ra} | {mj} | {g} | {len(both)} | constant | — |")
                    continue
                lo, hi = interval(x, y, rng)
                print(f"| {ra} | {mj} | {g} | {len(both)} | {r:+.2f} | [{lo:+.2f}, {hi:+.2f}] |")
        print("\n| condition | grasp | mean k, rested | mean k, not rested | ρ(k, mean resistance) of the rested |")
        print("|---|---|---:|---:|---:|")
        for rows, conds in [(old, ["rapier_force", "rapier_stroke"]), (new, ["mujoco_force", "mujoco_stroke"])]:
            for c in conds:
                for g in GRASPS:
                    mine = [r for r in rows if r["condition"] == c and r["grasp"] == g and r["arm"] == "step2"]
                    yes = [r for r in mine if r["rested"] == "true"]
                    no = [r for r in mine if r["rested"] != "true"]
                    k = lambda rs: [float(r["k_spring_nm_per_rad"]) for r in rs]
                    mean = lambda x: f"{sum(x) / len(x):.4f}" if x else "—"
                    r = spearman(k(yes), [float(r["resist_mean"]) for r in yes]) if len(yes) > 2 else None
                    rho = "—" if r is None else f"{r:+.2f}"
                    print(f"| {c} | {g} | {mean(k(yes))} | {mean(k(no))} | {rho} |")
        print()
        with open(new_path / "rows_without_locked.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(new[0].keys()), lineterminator="\n")
            w.writeheader()
            for r in new:
                if (r["design"], r["arm"], r["condition"], r["grasp"]) not in locked:
                    w.writerow(r)


if __name__ == "__main__":
    main(*sys.argv[1:3])
