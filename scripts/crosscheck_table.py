#!/usr/bin/env python3
"""The cross-check table of docs/physics.md ("The cross-check") from
`handopt crosscheck --resist --json` of each design.

    for d in article_table3 article_table4 handopt_pgr handopt_torque; do
        handopt crosscheck hands/anthropomorphic16.toml --design hands/designs/$d.toml --resist --json > $d.json
    done
    python3 scripts/crosscheck_table.py article_table3.json article_table4.json handopt_pgr.json handopt_torque.json

Per grasp the last phase in each engine (status, how far its object moved),
the summed normal force and its difference, the largest posture
difference, Q_eps, the resistance's minimum and mean over the directions
(— where the release did not rest: no grasp to load), and the links of
each engine's closing that are locked. Every judgement is handopt's own;
this script re-derives none. Standard library only.
"""

import json
import pathlib
import sys

NAMES = {
    "article_table3": "article Table III",
    "article_table4": "article Table IV",
    "handopt_pgr": "handopt PGR",
    "handopt_torque": "handopt torque",
}


def phase(r):
    """The last phase of a result: the release where there is one."""
    return r.get("release") or r["closing"]


def outcome(r):
    p = phase(r)
    return f"{p['status'].replace('_', ' ')}, {1000 * p['object_displacement_m']:.1f} mm"


def resistance(r):
    s = r.get("resist")
    return "—" if s is None else f"{s['min']:.3f} / {s['mean']:.3f}"


def locked(r):
    return ", ".join(r["closing"]["locked_links"]) or "—"


def main(files):
    print("| design | grasp | rapier | MuJoCo | ΣFn rapier, N | ΣFn MuJoCo, N | Δ | max Δq, rad "
          "| Q_eps rapier | Q_eps MuJoCo | resistance min / mean, rapier (N) | MuJoCo (N) | locked at the closing, rapier / MuJoCo |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for f in files:
        design = NAMES.get(pathlib.Path(f).stem, pathlib.Path(f).stem)
        for g in json.load(open(f)):
            ra, mj = g["rapier"], g["mujoco"]
            d = g["normal_force_difference"]
            delta = "—" if d is None else f"{100 * d:+.0f} %"
            print(f"| {design} | {g['grasp']} | {outcome(ra)} | {outcome(mj)} "
                  f"| {g['rapier_normal_force_n']:.2f} | {g['mujoco_normal_force_n']:.2f} | {delta} "
                  f"| {g['posture_difference_rad']:.2f} | {phase(ra)['q_eps']:.3f} | {phase(mj)['q_eps']:.3f} "
                  f"| {resistance(ra)} | {resistance(mj)} | {locked(ra)} / {locked(mj)} |")


if __name__ == "__main__":
    main(sys.argv[1:])
