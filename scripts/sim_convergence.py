#!/usr/bin/env python3
"""Convergence of the closing simulations in the engine's settings.

Runs `handopt simulate` on every grasp of two designs at the chosen settings
and with each setting changed alone (contact stiffness x3, time step /2,
solver iterations x2), and prints a Markdown table of the per-grasp summed
normal force and force-weighted Q_eps of both phases, with the largest
relative change against the chosen settings.

    python3 scripts/sim_convergence.py [--handopt target/release/handopt]
        [--force 10] [--design hands/designs/article_table3.toml ...] [--grasp G ...]
        [--engine mujoco]   # MuJoCo's settings: step /2, iterations x2, no-slip x2

Standard library only; docs/physics.md, "Closing simulations", shows its output.
"""

import argparse
import json
import subprocess
import sys

HAND = "hands/anthropomorphic16.toml"
DESIGNS = ["hands/designs/article_table3.toml", "hands/designs/article_table4.toml"]


def variants(hz, dt, it):
    """The chosen settings and each changed alone (rapier)."""
    base = {"--contact-hz": hz, "--dt": dt, "--iterations": it}
    changes = [("chosen", {}), ("contacts x3", {"--contact-hz": 3 * hz}), ("step /2", {"--dt": dt / 2}), ("iterations x2", {"--iterations": 2 * it})]
    return settings(base, changes)


def mujoco_variants(dt, it, noslip):
    """MuJoCo's chosen settings and each changed alone: the time step (its
    contacts' solref follows it, 2 dt), the solver iterations, the no-slip
    iterations."""
    base = {"--engine": "mujoco", "--dt": dt, "--mujoco-iterations": it, "--mujoco-noslip": noslip}
    changes = [("chosen", {}), ("step /2", {"--dt": dt / 2}), ("iterations x2", {"--mujoco-iterations": 2 * it}), ("no-slip x2", {"--mujoco-noslip": 2 * noslip})]
    return settings(base, changes)


def settings(base, changes):
    out = []
    for name, c in changes:
        s = {**base, **c}
        out.append((name, [x for k, v in s.items() for x in (k, str(v))]))
    return out


def simulate(handopt, design, force, extra, protocol, grasps):
    cmd = [handopt, "simulate", HAND, "--design", design, "--tendon-force", str(force), "--protocol", protocol, "--json"]
    for g in grasps or []:
        cmd += ["--grasp", g]
    out = subprocess.run(cmd + extra, check=True, capture_output=True, text=True).stdout
    return json.loads(out)["results"]


def numbers(result, phase):
    p = result.get(phase)
    if p is None:
        return None
    return (sum(c["normal_force"] for c in p["contacts"]), p["q_eps"], p["status"])


def change(a, b):
    """Relative change of b against a; absolute when a is zero."""
    if a == 0.0:
        return abs(b)
    return abs(b - a) / abs(a)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--handopt", default="target/release/handopt")
    ap.add_argument("--force", type=float, default=10.0)
    ap.add_argument("--design", action="append")
    ap.add_argument("--contact-hz", type=float, default=3000.0)
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--iterations", type=int, default=32)
    ap.add_argument("--protocol", default="two-phase")
    ap.add_argument("--grasp", action="append", help="only this grasp (repeatable; default all)")
    ap.add_argument("--engine", default="rapier", choices=["rapier", "mujoco"])
    ap.add_argument("--mujoco-iterations", type=int, default=100)
    ap.add_argument("--mujoco-noslip", type=int, default=10)
    a = ap.parse_args()
    if a.engine == "mujoco":
        VARIANTS = mujoco_variants(a.dt, a.mujoco_iterations, a.mujoco_noslip)
    else:
        VARIANTS = variants(a.contact_hz, a.dt, a.iterations)
    designs = a.design or DESIGNS
    print("| design | grasp | phase | Σ fn N (chosen) | max change | Q_eps fw (chosen) | max change | statuses |")
    print("|---|---|---|---:|---:|---:|---:|---|")
    worst = {"closing": [0.0, 0.0], "release": [0.0, 0.0]}
    for d in designs:
        runs = [simulate(a.handopt, d, a.force, extra, a.protocol, a.grasp) for _, extra in VARIANTS]
        for gi, base in enumerate(runs[0]):
            for phase in ["closing", "release"]:
                ref = numbers(base, phase)
                if ref is None:
                    continue
                others = [numbers(r[gi], phase) for r in runs[1:]]
                statuses = {ref[2]} | {o[2] for o in others if o}
                if any(o is None for o in others):
                    print(f"| {d} | {base['grasp']} | {phase} | {ref[0]:.3f} | a variant has no {phase} | | | |")
                    continue
                cf = max(change(ref[0], o[0]) for o in others)
                cq = max(change(ref[1], o[1]) for o in others)
                if statuses == {"settled"}:
                    worst[phase][0] = max(worst[phase][0], cf)
                    worst[phase][1] = max(worst[phase][1], cq)
                name = d.split("/")[-1].removesuffix(".toml")
                print(
                    f"| {name} | {base['grasp']} | {phase} | {ref[0]:.3f} | {100 * cf:.1f} % | "
                    f"{ref[1]:.4f} | {100 * cq:.1f} %{'' if ref[1] else ' (abs)'} | {', '.join(sorted(statuses))} |"
                )
    for phase, (cf, cq) in worst.items():
        print(f"\nWorst change where every variant settled, {phase}: Σ fn {100 * cf:.1f} %, Q_eps {100 * cq:.1f} %", file=sys.stderr)


if __name__ == "__main__":
    main()
