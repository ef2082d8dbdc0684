"""MuJoCo as an engine of `handopt simulate --engine mujoco`.

handopt runs this as a long-lived worker (`python -u -c <this file>`) and
speaks one JSON object per line on its stdin and stdout. The worker only
steps: the protocol -- phases, rest and force-balance tests, the
resistance's ramps, trials and bisection, "held", every threshold -- is
handopt's (plugins/sim/src/engine.rs) and arrives as numbers with each
request. Requests (`op`):

- `load` {xml, joints}: compile the exported model (`handopt hand export
  --mjcf --grasp G`), reset to its keyframe `open`; data 0. Replies the
  time step, the object's mass, the state and the model's settings (MuJoCo
  version, solver and no-slip iterations, the object's solref and solimp,
  the friction cone).
- `advance` {data, steps, ramp, watch}: up to `steps` steps. Before each,
  with a ramp {force, torque, k0, per_step, until}, the object carries
  min((k0 + i) per_step, until) times the unit wrench (i = 1, 2, ...);
  the run stops after the step whose load reached `until`. After each
  step it stops when the object is not finite (`diverged`), is beyond
  `lost_m` of `origin` (`lost`), or with `leave` {x0, r0, distance, turn}
  past that distance or turn of that pose (`left`). Replies the steps
  run, how it ended, the last load, the object's velocity before the
  last step and the state.
- `contacts` {data}: every object contact that bears force: the link (the
  hand geom's name), the point, the inward normal, the force and torque
  on the object (world), the signed distance.
- `release` {data}: deactivate the weld `hold`; the object, at rest at
  its fixed twin's pose, collides in its place (while held the links touch
  the twin `object_fixture`, a mocap body: fixed, as rapier's held object).
- `gravity` {data, g}: gravity of that data (m/s^2).
- `fork` {data} -> {data}: a copy; `free` {data}.

The state: joint values in the order of `joints`, the object's centre,
quaternion (w, x, y, z), linear (world) and angular velocity.
"""

import copy
import json
import math
import os
import sys

# The protocol's channel is the stdout handopt reads; anything MuJoCo or
# Python prints goes to stderr.
CHANNEL = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)

try:
    import mujoco
    import numpy as np
except ImportError as e:
    print(f"no MuJoCo in this Python ({sys.executable}): {e}", file=sys.stderr)
    sys.exit(4)


class Model:
    def __init__(self, xml, joints):
        self.m = mujoco.MjModel.from_xml_string(xml)
        m = self.m
        self.obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self.obj_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object")
        self.hold = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "hold")
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object")
        self.qadr = int(m.jnt_qposadr[jid])
        self.vadr = int(m.jnt_dofadr[jid])
        self.q_of = []
        for name in joints:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValueError(f"the model has no joint {name}")
            self.q_of.append(int(m.jnt_qposadr[j]))
        self.geom_name = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(m.ngeom)]
        self.data = {}
        self.next = 0
        d = mujoco.MjData(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "open")
        if key < 0:
            raise ValueError("the model has no keyframe 'open' (export it with --grasp)")
        mujoco.mj_resetDataKeyframe(m, d, key)
        self.mass = float(m.body_mass[self.obj])
        # Held, the links touch the object's fixed (mocap) twin, as rapier's
        # held object is a fixed body; the free object, held by the weld,
        # touches nothing until the release swaps their collision bits.
        self.fixture = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "object_fixture")
        self.touched = self.fixture if self.hold >= 0 and self.fixture >= 0 else self.obj_geom
        mujoco.mj_forward(m, d)
        self.add(d, np.zeros(3))

    def add(self, d, g):
        i = self.next
        self.next += 1
        self.data[i] = (d, np.array(g, dtype=float))
        return i

    def state(self, d):
        a, b = self.qadr, self.vadr
        return {
            "q": [float(d.qpos[k]) for k in self.q_of],
            "x": d.qpos[a : a + 3].tolist(),
            "r": d.qpos[a + 3 : a + 7].tolist(),
            "v": d.qvel[b : b + 3].tolist(),
            "w": d.qvel[b + 3 : b + 6].tolist(),
        }

    def advance(self, req):
        d, g = self.data[req["data"]]
        m = self.m
        m.opt.gravity[:] = g
        ramp, watch = req.get("ramp"), req["watch"]
        a, b = self.qadr, self.vadr
        origin = tuple(watch["origin"])
        lost = watch["lost_m"]
        leave = watch.get("leave")
        if leave is not None:
            x0, r0 = tuple(leave["x0"]), np.array(leave["r0"])
            dist, turn = leave["distance"], leave["turn"]
        if ramp is not None:
            f, t = np.array(ramp["force"]), np.array(ramp["torque"])
            k0, per, until = ramp["k0"], ramp["per_step"], ramp["until"]
            body = d.xfrc_applied[self.obj]
        load, ended, run = 0.0, "ran", 0
        v_before = d.qvel[b : b + 3].copy()
        for i in range(1, req["steps"] + 1):
            if ramp is not None:
                load = min((k0 + i) * per, until)
                np.multiply(f, load, out=body[:3])
                np.multiply(t, load, out=body[3:])
            v_before[:] = d.qvel[b : b + 3]
            mujoco.mj_step(m, d)
            run = i
            x = d.qpos[a : a + 3].tolist()
            # One sum each: a NaN or an infinity anywhere makes it so (a
            # state past 1e308 overflows it: diverged as well).
            if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())):
                ended = "diverged"
                break
            if math.dist(x, origin) > lost:
                ended = "lost"
                break
            if leave is not None:
                r = d.qpos[a + 3 : a + 7]
                c = min(1.0, abs(float(r @ r0)))
                if math.dist(x, x0) > dist or 2.0 * math.acos(c) > turn:
                    ended = "left"
                    break
            if ramp is not None and load >= until:
                break
        return {
            "steps": run,
            "ended": ended,
            "load": load,
            "v_before": v_before.tolist(),
            "state": self.state(d),
        }

    def contacts(self, req):
        d, _ = self.data[req["data"]]
        m = self.m
        out = []
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self.touched not in (c.geom1, c.geom2):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            if f6[0] <= 0.0:
                continue
            frame = c.frame.reshape(3, 3)
            # The frame's normal points from geom1 to geom2; the wrench in
            # the frame acts on geom2 from geom1.
            force, torque = frame.T @ f6[:3], frame.T @ f6[3:]
            if c.geom2 == self.touched:
                link, n = c.geom1, frame[0]
            else:
                link, n, force, torque = c.geom2, -frame[0], -force, -torque
            out.append(
                {
                    "link": self.geom_name[link],
                    "p": c.pos.tolist(),
                    "n": n.tolist(),
                    "f": force.tolist(),
                    "m": torque.tolist(),
                    "dist": float(c.dist),
                }
            )
        return {"contacts": out}

    def release(self, req):
        d, _ = self.data[req["data"]]
        if self.hold >= 0 and d.eq_active[self.hold]:
            d.eq_active[self.hold] = 0
            if self.touched == self.fixture:
                self.take_fixtures_place(d)
        d.qvel[self.vadr : self.vadr + 6] = 0.0
        # The contacts of the released state (the object's, not the twin's).
        mujoco.mj_forward(self.m, d)
        return {"state": self.state(d)}

    def take_fixtures_place(self, d):
        """The free object at its fixed twin's pose, colliding as the twin
        did (the geoms' bits, and their bodies', which the broad phase
        reads); the twin colliding with nothing."""
        m, f, o = self.m, self.fixture, self.obj_geom
        fb, ob = m.geom_bodyid[f], m.geom_bodyid[o]
        for bits, twin, obj in ((m.geom_contype, f, o), (m.geom_conaffinity, f, o), (m.body_contype, fb, ob), (m.body_conaffinity, fb, ob)):
            bits[obj], bits[twin] = bits[twin], 0
        self.touched = o
        d.qpos[self.qadr : self.qadr + 3] = m.body_pos[fb]
        d.qpos[self.qadr + 3 : self.qadr + 7] = m.body_quat[fb]

    def gravity(self, req):
        d, _ = self.data[req["data"]]
        self.data[req["data"]] = (d, np.array(req["g"], dtype=float))
        return {}

    def fork(self, req):
        d, g = self.data[req["data"]]
        return {"data": self.add(copy.copy(d), g.copy())}

    def free(self, req):
        self.data.pop(req["data"], None)
        return {}


def main():
    model = None
    for line in sys.stdin:
        req = json.loads(line)
        op = req["op"]
        try:
            if op == "load":
                model = Model(req["xml"], req["joints"])
                d, _ = model.data[0]
                m, g = model.m, model.obj_geom
                reply = {
                    "timestep": float(m.opt.timestep),
                    "mass": model.mass,
                    "state": model.state(d),
                    "settings": {
                        "version": mujoco.__version__,
                        "iterations": int(m.opt.iterations),
                        "noslip_iterations": int(m.opt.noslip_iterations),
                        "solref": m.geom_solref[g].tolist(),
                        "solimp": m.geom_solimp[g].tolist(),
                        "cone": mujoco.mjtCone(m.opt.cone).name.removeprefix("mjCONE_").lower(),
                    },
                }
            else:
                reply = getattr(model, op)(req)
        except Exception as e:  # the reply names it; handopt stops there
            reply = {"error": f"{type(e).__name__}: {' '.join(str(e).split())}"}
        CHANNEL.write(json.dumps(reply) + "\n")
        CHANNEL.flush()


if __name__ == "__main__":
    main()
