"""handopt from Python against the command line (the same numbers to the
bit), the SynGrasp references, and bad input. Run by tests/python/run.sh
(CI): HANDOPT_CLI names the `handopt` binary, HANDOPT_PLUGIN the example
plugin library."""

import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import handopt

REPO = pathlib.Path(__file__).resolve().parents[2]
HAND = REPO / "hands/anthropomorphic16.toml"
TABLE3 = REPO / "hands/designs/article_table3.toml"
CLI = os.environ.get("HANDOPT_CLI", str(REPO / "target/debug/handopt"))


def cli(*args):
    out = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def cli_eval(file, grasp, metric, *extra):
    doc = json.loads(cli("eval", file, "--grasp", grasp, "--metric", metric, "--json", *extra))
    return doc["results"][0]


@pytest.fixture(scope="module")
def hand():
    return handopt.Hand.load(HAND)


def test_a_hand_loads_with_its_grasps_joints_and_parameters(hand):
    assert hand.grasps == ["power", "cylindrical", "precision", "pinch", "oblique"]
    assert len(hand.joints) == 16 and hand.joints[1] == "thumb_mcp"
    assert hand.parameters["k_spring_nm_per_rad"] > 0
    assert hand.validate() == []
    g = hand.grasp("pinch", design=TABLE3)
    n = len(g.contact_points)
    assert g.G.shape == (6, 3 * n) and g.J.shape == (3 * n, 16)
    assert g.K.shape == (3 * n, 3 * n) and g.GKR.shape == (3 * n, 6)
    assert g.contact_frames.shape == (n, 3, 3)
    # The frames are orthonormal, the normal last; G K Gᵀ G_K^R-consistent.
    f = g.contact_frames
    assert np.allclose(np.einsum("cij,ckj->cik", f, f), np.eye(3))
    assert np.allclose(f[:, 2, :], g.normals)
    assert np.allclose(g.G @ g.GKR, np.eye(6), atol=1e-9)
    assert set(g.actuation) == {"R", "Kt", "Ks"}


@pytest.mark.parametrize("metric", ["pgr", "pgr_margin", "pcr", "q_eps", "unbalanced_torque", "manip_volume"])
@pytest.mark.parametrize("grasp", ["precision", "pinch"])
def test_values_equal_the_clis_to_the_bit(hand, metric, grasp):
    want = cli_eval(HAND, grasp, metric, "--design", TABLE3)
    got = handopt.evaluate(hand, metric, grasp=grasp, design=str(TABLE3))
    assert got.value == want["value"]
    assert got.status == want["details"]["status"]
    assert got.details == want["details"]


def test_set_keys_are_checked_as_the_cli_checks_them(hand):
    want = cli_eval(HAND, "pinch", "pgr", "--set", "mu=0.3", "--set", "mode=syngrasp")
    got = handopt.evaluate(hand, "pgr", grasp="pinch", mu=0.3, mode="syngrasp")
    assert got.value == want["value"]
    with pytest.raises(handopt.HandoptError, match=r"mu: a number, got \"x\""):
        handopt.evaluate(hand, "q_eps", grasp="pinch", mu="x")
    with pytest.raises(handopt.HandoptError, match="handopt.evaluate: nonsense: a parameter the metric reads"):
        handopt.evaluate(hand, "q_eps", grasp="pinch", nonsense=1)


def test_a_design_dict_equals_the_design_file(hand):
    d = dict(line.split(" = ") for line in TABLE3.read_text().splitlines() if " = " in line and not line.startswith("#"))
    d = {k.strip(): float(v) for k, v in d.items()}
    a = handopt.evaluate(hand, "pgr_margin", grasp="pinch", design=d)
    b = handopt.evaluate(hand, "pgr_margin", grasp="pinch", design=TABLE3)
    assert a.value == b.value
    with pytest.raises(handopt.HandoptError, match="design: k_spring_nm_per_rad: a finite number"):
        handopt.evaluate(hand, "pgr", grasp="pinch", design={"k_spring_nm_per_rad": float("nan")})


def syngrasp_fields(name):
    case = json.loads((REPO / "tests/reference" / f"{name}.json").read_text())
    m, c, p = case["matrices"], case["contacts"], case["params"]
    fields = dict(
        name=case["case"], G=np.array(m["G"]), J=np.array(m["J"]), Kc=np.array(m["Kc"]),
        Kq=np.array(m["Kq"]), S=np.array(m["S"]), Kz=np.array(m["Kz"]),
        normals=np.array(c["normals"]), contact_points=np.array(c["points"]),
        object_center=c["object_center"], mu=p["mu"], fmin=p["fmin"], fmax=p["fmax"],
        epsilon=p["k_epsilon"], w=p["w"], ks=p["pgr_contact_stiffness_ks"], length_unit="mm",
    )
    return case, fields


CASES = [
    "paradigmatic_3tips_syn3",
    "paradigmatic_4tips_syn4_load",
    "paradigmatic_5tips_syn3",
    "threefingered_tips_full",
    "underactuated1_tendon_S6",
    "underactuated1_6c_S3_springs",
]


@pytest.mark.parametrize("name", CASES)
def test_syngrasp_references_through_from_arrays(name, tmp_path):
    case, fields = syngrasp_fields(name)
    g = handopt.Grasp.from_arrays(**fields)
    pcr = handopt.evaluate(g, "pcr", mode="syngrasp")
    want = case["pcr"]["converged"]["PCR"]
    # Two references are zero to round-off (≈ 1e-12): handopt says 0, infeasible.
    assert abs(pcr.value - want) <= 1e-6 * abs(want) + 1e-9, (pcr.value, want)
    pgr = handopt.evaluate(g, "pgr", mode="syngrasp", pgr_search="exact")
    want = case["pgr"]["syngrasp_keep_z"]["PGR_converged"]
    assert abs(pgr.value - want) <= 1e-6 * abs(want), (pgr.value, want)
    # The same grasp from its file: the same numbers to the bit.
    doc = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in fields.items()}
    doc["schema"] = "handopt-linear-grasp/1"
    f = tmp_path / "g.json"
    f.write_text(json.dumps(doc))
    from_file = handopt.Hand.load(f)
    for metric in ["pcr", "pgr", "q_eps"]:
        a = handopt.evaluate(g, metric)
        b = handopt.evaluate(from_file, metric)
        assert a.value == b.value and a.details == b.details
        assert a.value == cli_eval(f, case["case"], metric)["value"]
    assert np.array_equal(g.G, np.array(fields["G"]))


def test_bad_arrays_are_refused_by_key():
    _, fields = syngrasp_fields("paradigmatic_3tips_syn3")
    bad = dict(fields, G=fields["G"][:, :-1])
    with pytest.raises(handopt.HandoptError, match=r"handopt.Grasp.from_arrays: G"):
        handopt.Grasp.from_arrays(**bad)
    nan = dict(fields, J=fields["J"].copy())
    nan["J"][0, 0] = np.nan
    with pytest.raises(handopt.HandoptError, match=r"J\[0\]\[0\]: a finite number"):
        handopt.Grasp.from_arrays(**nan)
    with pytest.raises(handopt.HandoptError, match="unknown field `Gx`"):
        handopt.Grasp.from_arrays(Gx=1, **fields)


def test_bad_files_raise_with_the_file_named(tmp_path):
    with pytest.raises(handopt.HandoptError, match="missing.toml"):
        handopt.Hand.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(HAND.read_text().replace('schema = "handopt-hand/1"', 'schema = "handopt-hand/1"\nbogus = 1', 1))
    with pytest.raises(handopt.HandoptError, match="bad.toml") as e:
        handopt.Hand.load(bad)
    assert isinstance(e.value, ValueError)


def test_a_plugin_metric_equals_the_clis():
    lib = os.environ.get("HANDOPT_PLUGIN")
    if not lib:
        pytest.skip("HANDOPT_PLUGIN not set (tests/python/run.sh sets it)")
    added = handopt.load_plugin(lib)
    assert "stiffness_volume" in added and "stiffness_volume" in handopt.metrics()
    file = REPO / "hands/paradigmatic20.toml"
    got = handopt.evaluate(handopt.Hand.load(file), "stiffness_volume", grasp="tips3")
    assert got.value == cli_eval(file, "tips3", "stiffness_volume", "--plugin", lib)["value"]


def test_preload_equals_the_clis(hand):
    want = json.loads(cli("preload", HAND, "--design", TABLE3, "--json"))
    got = handopt.preload(hand, design=TABLE3)
    assert got["objective"] == want["objective"]
    assert got["theta0"] == want["theta0"]
    with pytest.raises(handopt.HandoptError, match="preload: methd: one of method"):
        handopt.preload(hand, methd="qp")


def test_simulate_equals_the_clis(hand):
    want = json.loads(cli("simulate", HAND, "--grasp", "pinch", "--json"))["results"][0]
    got = handopt.simulate(hand, grasps=["pinch"])[0]
    assert got["status"] == want["status"] and got["held"] == want["held"]
    assert got["closing"]["contacts"] == want["closing"]["contacts"]
    assert got["joints"] == hand.joints
    with pytest.raises(handopt.HandoptError, match="tendon_force_n"):
        handopt.simulate(hand, grasps=["pinch"], tendon_force_n=-1.0)
    with pytest.raises(handopt.HandoptError, match="unknown field `tendon_force`"):
        handopt.simulate(hand, grasps=["pinch"], tendon_force=10)


def test_export_mjcf_is_the_clis(hand, tmp_path):
    out = tmp_path / "h.xml"
    cli("hand", "export", HAND, "--mjcf", out, "--grasp", "pinch")
    assert hand.export_mjcf(grasp="pinch") == out.read_text()


def test_run_returns_the_report(tmp_path):
    script = REPO / "tests/fixtures/quick_study.rhai"
    r = handopt.run(script, seed=3, budget=12, out=tmp_path / "py")
    cli("run", script, "--seed", 3, "--budget", 12, "--out", tmp_path / "cli")
    want = json.loads((tmp_path / "cli/report.json").read_text())
    assert r["termination"] == "budget" and r["evaluations"] == 12
    assert r["report"]["best"] == want["best"]
    assert set(r["best"]["design"]) == {"r_imcp_mm", "r_mmcp_mm", "r_tmcp_mm", "k_spring_nm_per_rad"}
    assert pathlib.Path(r["dir"], "report.json").exists()


def test_urdf_and_mjcf_hands_load(tmp_path):
    inspire = handopt.Hand.load(REPO / "hands/inspire_rh56.toml")
    assert inspire.grasps == ["precision", "pinch"] and len(inspire.joints) == 12
    r = handopt.evaluate(inspire, "pcr", grasp="pinch")
    assert r.value == cli_eval(REPO / "hands/inspire_rh56.toml", "pinch", "pcr")["value"]
    # A raw URDF: the hand `handopt hand from-urdf` starts (its template grasp).
    raw = handopt.Hand.load(REPO / "hands/urdf/inspire_hand_right.urdf")
    assert raw.joints == inspire.joints
    mjcf = sorted((REPO / "tests/fixtures/mjcf").glob("*.xml"))[0]
    m = handopt.Hand.load(mjcf)
    assert len(m.joints) > 0


def test_other_threads_run_while_an_evaluation_runs(hand):
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    for _ in range(20):
        handopt.evaluate(hand, "pgr", grasp="power")
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # The counter ran through the evaluations (at 1 ms a tick, most of them).
    assert len(during) > 0.3 * (end - start) / 0.001, (end - start, len(during))


def test_other_threads_run_while_a_long_call_runs(hand):
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    handopt.simulate(hand, grasps=["pinch"])
    end = time.perf_counter()
    done.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    assert end - start > 0.05 and len(during) > 10, (end - start, len(during))


def test_ctrl_c_interrupts_a_run_which_stays_resumable(tmp_path):
    code = (
        "import handopt, sys\n"
        "try:\n"
        f"    handopt.run({str(REPO / 'tests/fixtures/quick_study.rhai')!r}, budget=1000000, out={str(tmp_path / 'r')!r})\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True); sys.exit(7)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    time.sleep(3.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=30)
    answered = time.perf_counter() - sent
    assert p.returncode == 7 and "interrupted" in out
    assert answered < 2.0, f"KeyboardInterrupt after {answered:.2f} s"
    # The run goes on from its trace (its lock's process gone) to a larger budget.
    trace = (tmp_path / "r/trace.jsonl").read_text().splitlines()
    assert len(trace) > 10
    cli("run", "--resume", tmp_path / "r", "--budget", len(trace) + 20)
    report = json.loads((tmp_path / "r/report.json").read_text())
    assert report["evaluations"] == len(trace) + 20 and report["replayed"] >= len(trace) - 1


def test_the_readme_example_runs():
    text = (REPO / "README.md").read_text()
    block = re.search(r"<!-- python-example -->\n```python\n(.*?)```", text, re.S)
    assert block, "README.md has the Python example between its markers"
    env = {"__name__": "__main__"}
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        exec(compile(block.group(1), "README.md", "exec"), env)
    finally:
        os.chdir(cwd)
