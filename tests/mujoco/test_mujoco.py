"""MuJoCo as the oracle of handopt's MJCF export (docs/physics.md, "MuJoCo").

Run by tests/mujoco/run.sh (which makes the Python with `mujoco` and points
HANDOPT at the binary); each test names what it checks against what.
"""

import json
import os
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
HANDOPT = os.environ.get("HANDOPT", str(ROOT / "target" / "debug" / "handopt"))
HANDS = ["anthropomorphic16", "paradigmatic20", "inspire_rh56"]
TMP = Path(tempfile.mkdtemp(prefix="handopt-mujoco-tests-"))


def handopt(*args):
    p = subprocess.run([HANDOPT, *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def export(hand_file, *extra, name=None):
    out = TMP / f"{name or Path(hand_file).stem}.xml"
    code, _, err = handopt("hand", "export", hand_file, "--mjcf", out, "--force", *extra)
    assert code == 0, err
    return mujoco.MjModel.from_xml_path(str(out)), out


def hinge_joints(m):
    return [j for j in range(m.njnt) if int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE)]


def mimics(m):
    """joint1 -> (joint2, offset, multiplier) of the joint equalities, in
    absolute joint values: MuJoCo measures both from qpos0 (their refs),
    q1 − q1_0 = c0 + c1 (q2 − q2_0)."""
    out = {}
    for e in range(m.neq):
        if int(m.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT):
            j1, j2 = m.eq_obj1id[e], m.eq_obj2id[e]
            c0, c1 = m.eq_data[e][0], m.eq_data[e][1]
            r1, r2 = m.qpos0[m.jnt_qposadr[j1]], m.qpos0[m.jnt_qposadr[j2]]
            out[j1] = (j2, r1 + c0 - c1 * r2, c1)
    return out


def random_posture(m, d, rng):
    """Random values within the limits for the joints no equality couples,
    the coupled ones as MuJoCo's equalities make them; the --posture
    arguments of the free ones."""
    coupled = mimics(m)
    args = []
    for j in hinge_joints(m):
        if j in coupled:
            continue
        lo, hi = m.jnt_range[j] if m.jnt_limited[j] else (-1.0, 1.0)
        q = float(rng.uniform(lo, hi))
        d.qpos[m.jnt_qposadr[j]] = q
        args += ["--posture", f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)}={q!r}"]
    for j, (driver, offset, mult) in coupled.items():
        d.qpos[m.jnt_qposadr[j]] = offset + mult * d.qpos[m.jnt_qposadr[driver]]
    return args


def frame_errors(m, d, frames_json):
    """(largest difference, bodies compared) of `handopt hand frames --json`
    against MuJoCo's body frames, for every link that is a MuJoCo body (not
    the world, nor handopt's links at a joint's anchor)."""
    worst, compared = 0.0, 0
    for link in json.loads(frames_json)["links"]:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link["name"])
        if b <= 0:
            continue
        frame = np.array(link["frame"])
        worst = max(
            worst,
            np.abs(d.xpos[b] - frame[:3, 3]).max(),
            np.abs(d.xmat[b].reshape(3, 3) - frame[:3, :3]).max(),
        )
        compared += 1
    return worst, compared


def release(m, d):
    """The release as the export documents it: the weld off, the object
    colliding in its fixed twin's place (geoms' and bodies' bits)."""
    d.eq_active[m.equality("hold").id] = 0
    o, f = m.geom("object").id, m.geom("object_fixture").id
    ob, fb = m.geom_bodyid[o], m.geom_bodyid[f]
    for arr, a, b in ((m.geom_contype, f, o), (m.geom_conaffinity, f, o), (m.body_contype, fb, ob), (m.body_conaffinity, fb, ob)):
        arr[b], arr[a] = arr[a], 0


def twist_limit(m, rate=0.005, turn=np.radians(2)):
    """The moment about x (N·m, ramped at `rate` N·m/s after the closing and
    the release) at which the object has turned `turn`; with the summed
    normal force of its contacts at rest before the ramp."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("open").id)
    for _ in range(1000):
        mujoco.mj_step(m, d)
    release(m, d)
    for _ in range(500):
        mujoco.mj_step(m, d)
    f6 = np.zeros(6)
    fn = 0.0
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f6)
        fn += f6[0]
    obj = m.body("object").id
    q0, t, dq = d.xquat[obj].copy(), 0.0, np.zeros(3)
    while t < 20.0:
        d.xfrc_applied[obj, 3] = rate * t
        mujoco.mj_step(m, d)
        t += m.opt.timestep
        mujoco.mju_subQuat(dq, d.xquat[obj], q0)
        if np.linalg.norm(dq) > turn:
            break
    return fn, rate * t


class Export(unittest.TestCase):
    def test_bundled_hands_compile_with_every_grasp(self):
        for h in HANDS:
            f = ROOT / "hands" / f"{h}.toml"
            m, _ = export(f)
            self.assertGreater(m.nbody, 3, h)
            self.assertEqual(len(hinge_joints(m)), m.njnt, h)
        f = ROOT / "hands" / "anthropomorphic16.toml"
        doc = tomllib.loads(f.read_text())
        for g in [g["name"] for g in doc["grasps"]]:
            m, _ = export(f, "--grasp", g, name=f"a16_{g}")
            key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "open")
            self.assertGreaterEqual(key, 0, g)
            self.assertEqual(m.nq, 16 + 7, g)
            self.assertEqual(m.nu, 6, g)  # five flexor motors, the thumb's servo
            d = mujoco.MjData(m)
            mujoco.mj_resetDataKeyframe(m, d, key)
            mujoco.mj_forward(m, d)
            self.assertTrue(np.all(np.isfinite(d.qacc)), g)

    def test_body_frames_equal_handopts_at_several_postures(self):
        rng = np.random.default_rng(7)
        for h in HANDS:
            f = ROOT / "hands" / f"{h}.toml"
            m, _ = export(f)
            d = mujoco.MjData(m)
            worst = 0.0
            for trial in range(4):
                posture = random_posture(m, d, rng)
                mujoco.mj_kinematics(m, d)
                code, out, err = handopt("hand", "frames", f, "--json", *posture)
                self.assertEqual(code, 0, err)
                w, compared = frame_errors(m, d, out)
                worst = max(worst, w)
                self.assertEqual(compared, m.nbody - 1, h)
            self.assertLessEqual(worst, 1e-9, h)

    def test_tendon_moment_arms_are_the_designs_pulley_radii(self):
        f = ROOT / "hands" / "anthropomorphic16.toml"
        design_file = ROOT / "hands" / "designs" / "article_table4.toml"
        doc = tomllib.loads(f.read_text())
        design = tomllib.loads(design_file.read_text())
        params = doc["parameters"]
        m, _ = export(f, "--design", design_file, name="a16_table4")
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        l0 = d.ten_length.copy()
        h = 1e-6
        checked = 0
        for t in doc["tendons"]:
            ti = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t["name"])
            for joint, r in t["radii_m"].items():
                if isinstance(r, str):
                    r = design.get(r, params[r])
                    r = r["default"] if isinstance(r, dict) else r
                j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, joint)
                d.qpos[:] = 0.0
                d.qpos[m.jnt_qposadr[j]] = h
                mujoco.mj_forward(m, d)
                arm = (d.ten_length[ti] - l0[ti]) / h
                self.assertAlmostEqual(arm, float(r), delta=1e-9 * max(1.0, abs(r)))
                checked += 1
        self.assertEqual(checked, 15)

    def test_springs_are_the_articles_eq19(self):
        # MuJoCo's passive torque −k (q − springref) with springref = −θ0.
        f = ROOT / "tests" / "fixtures" / "two_finger_box.toml"
        m, _ = export(f, name="box_springs")
        d = mujoco.MjData(m)
        for name in ["ja", "jb"]:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            d.qpos[:] = 0.0
            d.qvel[:] = 0.0
            d.qpos[m.jnt_qposadr[j]] = 0.3
            mujoco.mj_forward(m, d)
            self.assertAlmostEqual(d.qfrc_spring[m.jnt_dofadr[j]], -0.01 * 0.3, delta=1e-15)

    def test_bad_requests_are_refused_by_name(self):
        f = ROOT / "hands" / "anthropomorphic16.toml"
        code, _, err = handopt("hand", "export", f, "--mjcf", TMP / "x.txt")
        self.assertEqual(code, 2)
        self.assertIn("--mjcf", err)
        code, _, err = handopt("hand", "export", f, "--mjcf", TMP / "x.xml", "--grasp", "nope")
        self.assertEqual(code, 2)
        self.assertIn("nope", err)
        code, _, err = handopt(
            "hand", "export", ROOT / "hands" / "paradigmatic20.toml", "--mjcf", TMP / "p.xml",
            "--grasp", "tips3",
        )
        self.assertEqual(code, 2)
        self.assertIn("tendon", err)


class Import(unittest.TestCase):
    MODEL = ROOT / "tests" / "fixtures" / "mjcf" / "two_finger.xml"

    def test_a_hand_written_model_imports_to_the_frames_mujoco_computes(self):
        # Default classes, childclass, an include, quat/euler/axisangle/xyaxes
        # in degrees, a joint off its body's origin, two joints in one body,
        # a slide, a joint coupling: handopt's frames against mj_kinematics.
        m = mujoco.MjModel.from_xml_path(str(self.MODEL))
        d = mujoco.MjData(m)
        rng = np.random.default_rng(3)
        worst, compared = 0.0, 0
        for trial in range(5):
            posture = random_posture(m, d, rng)
            mujoco.mj_forward(m, d)
            # The coupling as MuJoCo's own constraint sees it: satisfied.
            for i in range(d.nefc):
                if int(d.efc_type[i]) == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY):
                    self.assertLess(abs(d.efc_pos[i]), 1e-12)
            code, out, err = handopt("hand", "frames", self.MODEL, "--json", *posture)
            self.assertEqual(code, 0, err)
            w, n = frame_errors(m, d, out)
            worst, compared = max(worst, w), compared + n
        self.assertEqual(compared, 5 * (m.nbody - 1))
        self.assertLessEqual(worst, 1e-9)


class Closing(unittest.TestCase):
    def test_two_finger_box_closes_to_the_statics_in_both_engines(self):
        # Each finger's joint balance on the box face (tests/tests/commands/simulate.rs,
        # box_statics): q = asin((gap − r)/a), F = (r_p f_t − k q) / (a cos q).
        a, r, gap, rp, k, ft = 0.05, 0.005, 0.008, 0.01, 0.01, 10.0
        q = np.arcsin((gap - r) / a)
        statics = (rp * ft - k * q) / (a * np.cos(q))
        code, out, err = handopt(
            "crosscheck", ROOT / "tests" / "fixtures" / "two_finger_box.toml", "--json"
        )
        self.assertEqual(code, 0, err)
        row = json.loads(out)[0]
        self.assertTrue(row["mujoco"]["settings"]["engine"].startswith("mujoco "), row["mujoco"]["settings"])
        self.assertEqual(row["mujoco"]["settings"]["mujoco"]["version"], mujoco.__version__)
        closing = row["mujoco"]["closing"]
        self.assertEqual(closing["status"], "settled")
        forces = {c["link"]: c["normal_force"] for c in closing["contacts"]}
        self.assertEqual(sorted(forces), ["ja", "jb"])
        rapier = {c["link"]: c["normal_force"] for c in row["rapier"]["closing"]["contacts"]}
        for link, f in forces.items():
            self.assertLess(abs(f / statics - 1), 0.03, f"{link}: MuJoCo {f} N, statics {statics} N")
            self.assertLess(abs(f / rapier[link] - 1), 0.03, f"{link}: MuJoCo {f} N, rapier {rapier[link]} N")


    def test_the_contact_model_is_the_grasps_hard_or_soft(self):
        # docs/physics.md, "The contact model": a hard finger (condim 3) carries
        # no moment about its normal, a soft finger (condim 4) up to γ f_n. A
        # twist about the pinch line of the two-finger box (μ 0.5), ramped
        # after the release until the box turns 2°: the soft pinch's limit is
        # 2 γ f_n (its two contacts' normal forces as MuJoCo holds them), the
        # hard pinch's only the box's inertia against the ramp.
        src = (ROOT / "tests" / "fixtures" / "two_finger_box.toml").read_text()
        gamma = 0.005
        limits = {}
        for model, params in [
            ("hard", "mu = 0.5"),
            ("soft", f'mu = 0.5, contact_model = "soft_finger", torsional_friction_m = {gamma}'),
        ]:
            hand = TMP / f"box_{model}.toml"
            hand.write_text(src.replace("params = { mu = 0.0 }", f"params = {{ {params} }}"))
            m, _ = export(hand, "--grasp", "pinch", name=f"box_{model}")
            self.assertEqual(int(m.geom_condim[0]), 3 if model == "hard" else 4)
            limits[model] = twist_limit(m)
        fn, soft = limits["soft"]
        # fn sums both contacts: 2 γ f_n = γ Σ f_n.
        self.assertLess(abs(soft / (gamma * fn) - 1), 0.10, f"{soft} N·m against 2γf_n = {gamma * fn}")
        self.assertLess(limits["hard"][1], 0.1 * soft, limits)

    def test_a_model_mujoco_refuses_is_the_workers_reply_with_the_reason(self):
        # simulate --engine mujoco and crosscheck tell this (an `error` reply
        # to `load`) from a Python that cannot run MuJoCo (no reply).
        bad = (
            "<mujoco><worldbody><body name='b'><geom size='0.01'/></body>"
            "<body name='b'><geom size='0.01'/></body></worldbody></mujoco>"
        )
        p = subprocess.run(
            [sys.executable, str(ROOT / "scripts" / "mujoco" / "worker.py")],
            input=json.dumps({"op": "load", "xml": bad, "joints": []}) + "\n",
            capture_output=True,
            text=True,
        )
        self.assertEqual(p.returncode, 0, p.stderr)
        reply = json.loads(p.stdout)
        self.assertIn("repeated name", reply["error"])


if __name__ == "__main__":
    unittest.main()
