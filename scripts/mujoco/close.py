#!/usr/bin/env python3
"""The two-phase closing of `handopt simulate`, in MuJoCo.

Usage: close.py MODEL.xml [--max-time S] > result.json

MODEL.xml is `handopt hand export FILE --mjcf MODEL.xml --grasp G`: the
keyframe `open` is the closing's start posture with every tendon motor at
the closing's force, and the weld `hold` keeps the object at its planned
pose. Phase 1 (closing) steps until the hand rests; phase 2 (release)
deactivates the weld and steps until hand and object rest. The rest test
is the one `simulate` uses: over 0.2 s no joint moved more than 2 mrad,
the object neither more than 0.1 mm nor turned more than 2 mrad.

Prints JSON: per phase the status, time, posture (by joint name), the
object's displacement and turn from its planned pose, the deepest
penetration, and the contacts merged per link as `simulate` reports them
(`link`, `p` the force-weighted point, `n` the inward normal, the normal
and tangential force, `at_friction_limit`), which `handopt crosscheck`
scores with the same force-weighted wrench space as the rapier closing.
"""

import argparse
import json
import sys

import mujoco
import numpy as np

HELD_DISTANCE_M = 2e-3
HELD_TURN_RAD = np.deg2rad(2.0)
WINDOW_S = 0.2


def turn(q1, q2):
    """Angle between two unit quaternions (rad)."""
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * np.arccos(min(1.0, d))


# The exit status that says MuJoCo refused the model (not the Python):
# `handopt crosscheck` reports it as the model's failure, with MuJoCo's reason.
REFUSED = 3


class Closing:
    def __init__(self, path):
        try:
            self.m = mujoco.MjModel.from_xml_path(path)
        except ValueError as e:
            print(f"MuJoCo refused the model {path}: {' '.join(str(e).split())}", file=sys.stderr)
            sys.exit(REFUSED)
        self.d = mujoco.MjData(self.m)
        m = self.m
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "open")
        if key < 0:
            sys.exit(f"{path}: no keyframe 'open' (export it with --grasp)")
        mujoco.mj_resetDataKeyframe(m, self.d, key)
        mujoco.mj_forward(m, self.d)
        self.obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self.obj_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
        self.hold = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "hold")
        self.joints = [
            j
            for j in range(m.njnt)
            if int(m.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        ]
        self.x0 = self.d.xpos[self.obj].copy()
        self.r0 = self.d.xquat[self.obj].copy()
        mu = m.geom_friction[self.obj_geom][0]
        self.mu = float(mu)

    def snapshot(self):
        d = self.d
        q = np.array([d.qpos[self.m.jnt_qposadr[j]] for j in self.joints])
        return q, d.xpos[self.obj].copy(), d.xquat[self.obj].copy()

    def run(self, max_time):
        """Step until rest; (status, simulated time)."""
        m, d = self.m, self.d
        steps = int(np.ceil(max_time / m.opt.timestep))
        window = max(1, round(WINDOW_S / m.opt.timestep))
        ref, ref_step = self.snapshot(), 0
        for step in range(1, steps + 1):
            mujoco.mj_step(m, d)
            t = step * m.opt.timestep
            x = d.xpos[self.obj]
            if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
                return "diverged", t
            if np.linalg.norm(x - self.x0) > 0.5:
                return "lost", t
            if step - ref_step < window:
                continue
            now = self.snapshot()
            dq = np.max(np.abs(now[0] - ref[0])) if len(now[0]) else 0.0
            if dq < 2e-3 and np.linalg.norm(now[1] - ref[1]) < 1e-4 and turn(now[2], ref[2]) < 2e-3:
                return "settled", t
            ref, ref_step = now, step
        return "not_settled", steps * m.opt.timestep

    def contacts(self):
        """The link-object contacts merged per link (force-weighted point,
        inward normal, normal and friction force), and the deepest one."""
        m, d = self.m, self.d
        per = {}
        deepest = 0.0
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self.obj_geom not in (c.geom1, c.geom2):
                continue
            link_geom = c.geom2 if c.geom1 == self.obj_geom else c.geom1
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, link_geom)
            mujoco.mj_contactForce(m, d, i, f6)
            frame = c.frame.reshape(3, 3)
            # The frame's normal points from geom1 to geom2; the force in the
            # frame acts on geom2 from geom1.
            force_on_2 = frame.T @ f6[:3]
            if c.geom2 == self.obj_geom:
                on_object, n_in = force_on_2, frame[0]
            else:
                on_object, n_in = -force_on_2, -frame[0]
            fn = float(f6[0])
            if fn <= 0.0:
                continue
            deepest = max(deepest, -float(c.dist))
            e = per.setdefault(name, {"f": np.zeros(3), "p": np.zeros(3), "n": np.zeros(3), "fn": 0.0})
            e["f"] += on_object
            e["p"] += c.pos * fn
            e["n"] += n_in * fn
            e["fn"] += fn
        out = []
        for name in sorted(per):
            e = per[name]
            n = e["n"] / np.linalg.norm(e["n"])
            normal = float(e["f"] @ n)
            tangential = float(np.linalg.norm(e["f"] - n * normal))
            out.append(
                {
                    "link": name,
                    "p": (e["p"] / e["fn"]).tolist(),
                    "n": n.tolist(),
                    "normal_force": normal,
                    "tangential_force": tangential,
                    "at_friction_limit": self.mu > 0 and tangential >= 0.98 * self.mu * normal,
                }
            )
        return out, deepest

    def phase(self, status, time):
        m, d = self.m, self.d
        contacts, deepest = self.contacts()
        return {
            "status": status,
            "time_s": time,
            "posture_rad": {
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j): float(d.qpos[m.jnt_qposadr[j]])
                for j in self.joints
            },
            "object_displacement_m": float(np.linalg.norm(d.xpos[self.obj] - self.x0)),
            "object_turn_rad": turn(d.xquat[self.obj], self.r0),
            "max_penetration_m": deepest,
            "contacts": contacts,
        }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("--max-time", type=float, default=10.0)
    a = ap.parse_args()
    c = Closing(a.model)
    status, t = c.run(a.max_time)
    phases = {"closing": c.phase(status, t)}
    if status == "settled" and c.hold >= 0:
        c.d.eq_active[c.hold] = 0
        status, t = c.run(a.max_time)
        phases["release"] = c.phase(status, t)
    json.dump(
        {
            "engine": f"mujoco {mujoco.__version__}",
            "timestep_s": float(c.m.opt.timestep),
            "phases": phases,
        },
        sys.stdout,
        indent=1,
    )
    print()


if __name__ == "__main__":
    main()
