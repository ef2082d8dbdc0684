//! The unbalanced joint torque and the pre-load solvers (article step 2):
//! closed form against NNLS, the convex optimum against the grid and its
//! optimality conditions, the separable grid against the full grid, and
//! `handopt preload` end to end.

use handopt_core::{Design, GraspSystem, HandModel, QualityMetric};
use handopt_metrics::unbalanced::{
    Aggregate, TorqueModel, UnbalancedTorque, solve_convex, solve_grid, solve_qp,
};
use handopt_model::TomlHand;
use handopt_tests::*;
use nalgebra::DMatrix;
use serde_json::Value;

fn bundled() -> (Vec<GraspSystem>, TorqueModel) {
    let hand = TomlHand::load(&repo().join("hands/anthropomorphic16.toml")).unwrap();
    let gs: Vec<GraspSystem> = hand
        .grasps()
        .iter()
        .map(|g| hand.grasp_system(g, &Design::new()).unwrap())
        .collect();
    let refs: Vec<&GraspSystem> = gs.iter().collect();
    let m = TorqueModel::of(&refs).unwrap();
    (gs, m)
}

#[test]
fn the_closed_form_equals_nnls_and_the_metric_on_the_bundled_hand() {
    let (gs, m) = bundled();
    assert!(m.separable() && m.columns_disjoint());
    let mut rng = Lcg(3);
    for _ in 0..50 {
        let t: Vec<f64> = (0..m.k.len()).map(|_| rng.range(-0.5, 1.0)).collect();
        for g in 0..m.grasps.len() {
            let q = &m.grasps[g].1;
            let tau = nalgebra::DVector::from_fn(m.k.len(), |j, _| m.k[j] * (q[j] + t[j]));
            let nonneg: Vec<bool> = (0..m.r.ncols()).map(|c| c < m.n_tendons).collect();
            let by_nnls = handopt_metrics::nnls::solve(&m.r, &tau, &nonneg);
            let a = by_nnls.norm().powi(2);
            let b = m.grasp_sq_closed_form(g, &t);
            let c = m.grasp(g, &t);
            assert!((a - b).abs() <= 1e-12 * a.max(1e-12), "{a} vs {b}");
            assert!((c.value - by_nnls.norm()).abs() <= 1e-12 * c.value.max(1e-12));
            for (x, y) in c.tensions.iter().zip(by_nnls.x.iter()) {
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "tension {x} vs {y}"
                );
            }
        }
    }
    // The metric at the design's pre-loads (all 0 in the file).
    for g in &gs {
        let v = UnbalancedTorque.evaluate(g, &g.params).unwrap();
        let t = m.grasp(
            m.grasps.iter().position(|x| x.0 == g.name).unwrap(),
            &m.preload,
        );
        assert_eq!(v.value, t.value);
        assert!(v.value > 0.0);
        assert_eq!(v.details["tensions"].as_array().unwrap().len(), 5);
        assert!(
            v.details["tensions"]
                .as_array()
                .unwrap()
                .iter()
                .all(|x| x.as_f64().unwrap() >= 0.0)
        );
        assert_eq!(v.details["residual"].as_array().unwrap().len(), 16);
    }
}

/// F(θ0) = Σ q_g² is convex and C¹: at the box-constrained optimum its
/// projected gradient vanishes.
fn check_kkt(m: &TorqueModel, theta: &[f64]) {
    let f = |t: &[f64]| {
        (0..m.grasps.len())
            .map(|g| m.grasp(g, t).value.powi(2))
            .sum::<f64>()
    };
    let h = 1e-6;
    for j in m.variables() {
        let (lo, hi) = m.bounds[j];
        let mut tp = theta.to_vec();
        let mut tm = theta.to_vec();
        tp[j] += h;
        tm[j] -= h;
        let d = (f(&tp) - f(&tm)) / (2.0 * h);
        let tol = 1e-6;
        if theta[j] <= lo + 1e-9 {
            assert!(d >= -tol, "joint {j} at its lower bound with ∂F = {d}");
        } else if theta[j] >= hi - 1e-9 {
            assert!(d <= tol, "joint {j} at its upper bound with ∂F = {d}");
        } else {
            assert!(d.abs() <= tol, "joint {j} interior with ∂F = {d}");
        }
    }
}

#[test]
fn the_convex_optimum_meets_kkt_and_is_never_worse_than_the_grid() {
    let (_, m) = bundled();
    let (cont, qc) = solve_convex(&m, Aggregate::L2).unwrap();
    check_kkt(&m, &cont);
    let qp = solve_qp(&m, Aggregate::L2, 0.01).unwrap();
    let grid = solve_grid(&m, Aggregate::L2, 0.01).unwrap();
    assert!(
        qc <= grid.objective * (1.0 + 1e-9),
        "continuous {qc} > grid {}",
        grid.objective
    );
    assert!(
        qp.objective <= grid.objective * (1.0 + 1e-9),
        "qp {} > grid {}",
        qp.objective,
        grid.objective
    );
    // Every rounded pre-load is on the 0.01 grid and inside [0, 0.8].
    for j in m.variables() {
        let v = qp.theta0[j];
        assert!(
            (v * 100.0 - (v * 100.0).round()).abs() < 1e-9 && (0.0..=0.8).contains(&v),
            "{v}"
        );
    }
    // Pre-loading lowers the unbalanced torque from the unloaded springs.
    assert!(qp.objective < m.objective(&m.preload, Aggregate::L2));
}

/// A random hand of two fingers with `n` joints each, one tendon per finger.
fn random_model(rng: &mut Lcg, n: usize, grasps: usize) -> TorqueModel {
    let nq = 2 * n;
    let mut r = DMatrix::zeros(nq, 2);
    for j in 0..nq {
        r[(j, j / n)] = rng.range(0.005, 0.009);
    }
    TorqueModel {
        r,
        n_tendons: 2,
        k: (0..nq).map(|_| rng.range(0.05, 0.1)).collect(),
        joints: (0..nq).map(|j| format!("j{j}")).collect(),
        finger: (0..nq).map(|j| j / n).collect(),
        bounds: vec![(0.0, 0.8); nq],
        names: vec![None; nq],
        preload: vec![0.0; nq],
        grasps: (0..grasps)
            .map(|g| {
                (
                    format!("g{g}"),
                    (0..nq).map(|_| rng.range(-0.2, 1.5)).collect(),
                )
            })
            .collect(),
    }
}

#[test]
fn the_separable_grid_equals_the_full_grid_and_the_qp_is_never_worse() {
    let mut rng = Lcg(11);
    let step = 0.1;
    for case in 0..20 {
        let m = random_model(&mut rng, 2, 3);
        // The full grid, enumerated here: 9⁴ points.
        let axis: Vec<f64> = (0..=8).map(|i| i as f64 * step).collect();
        let mut full = f64::INFINITY;
        for a in &axis {
            for b in &axis {
                for c in &axis {
                    for d in &axis {
                        full = full.min(m.objective(&[*a, *b, *c, *d], Aggregate::L2));
                    }
                }
            }
        }
        let sep = solve_grid(&m, Aggregate::L2, step).unwrap();
        assert!(
            (sep.objective - full).abs() <= 1e-12 * full.max(1e-12),
            "case {case}: {} vs {full}",
            sep.objective
        );
        for agg in [Aggregate::L2, Aggregate::Sum, Aggregate::Max] {
            let g = solve_grid(&m, agg, step).unwrap();
            let q = solve_qp(&m, agg, step).unwrap();
            if agg == Aggregate::L2 {
                // The rounding and polish alone reach the grid's optimum.
                assert_eq!(q.grid_points, 0);
            }
            assert!(
                q.objective <= g.objective * (1.0 + 1e-9) + 1e-15,
                "case {case} {agg:?}: qp {} > grid {}",
                q.objective,
                g.objective
            );
            assert!(q.continuous.1 <= g.objective * (1.0 + 1e-9) + 1e-15);
        }
    }
}

#[test]
fn preload_prints_the_contract_and_refuses_bad_arguments() {
    let hand = repo().join("hands/anthropomorphic16.toml");
    let h = hand.to_str().unwrap();
    let (code, out, err) = cli(&["preload", h, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    for k in [
        "method",
        "aggregate",
        "objective",
        "objective_continuous",
        "theta0",
        "per_grasp",
        "seconds",
    ] {
        assert!(v.get(k).is_some(), "{k} missing");
    }
    assert_eq!(v["method"], "qp");
    assert_eq!(v["aggregate"], "l2");
    let t = v["theta0"].as_object().unwrap();
    assert_eq!(t.len(), 15);
    assert!(t.contains_key("theta0_imcp_rad"));
    let pg = v["per_grasp"].as_array().unwrap();
    assert_eq!(pg.len(), 5);
    let q: f64 = pg
        .iter()
        .map(|g| g["unbalanced_torque"].as_f64().unwrap().powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((q - v["objective"].as_f64().unwrap()).abs() < 1e-12);
    for (args, key) in [
        (vec!["--step", "0"], "--step"),
        (vec!["--aggregate", "median"], "--aggregate"),
        (vec!["--method", "anneal"], "--method"),
        (vec!["--method", "grid", "--aggregate", "max"], "--method"),
    ] {
        let mut a = vec!["preload", h];
        a.extend(args.iter());
        let (code, _, err) = cli(&a);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err}");
    }
    // A grid too fine to finish is refused with its size.
    let (code, _, err) = cli(&["preload", h, "--method", "grid", "--step", "0.00001"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--step") && err.contains("points per finger"),
        "{err}"
    );
    // Without springs the tendons alone cannot hold three joints per finger
    // (K_hand is singular): refused at load, naming the joints.
    let nospring = std::fs::read_to_string(&hand)
        .unwrap()
        .replace("spring_nm_per_rad = \"k_spring_nm_per_rad\", ", "");
    let dir0 = temp_dir("preload-nospring");
    let ns = dir0.join("h.toml");
    std::fs::write(&ns, nospring).unwrap();
    let (code, _, err) = cli(&["preload", ns.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("index_pip") && err.contains("have no spring"),
        "{err}"
    );
    // A linearised grasp has no posture.
    let dir = temp_dir("preload-linear");
    let lin = dir.join("g.json");
    std::fs::write(
        &lin,
        linear_grasp_json(&load_case("underactuated1_tendon_S6")).to_string(),
    )
    .unwrap();
    let (code, _, err) = cli(&["preload", lin.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("posture"), "{err}");
    // Pre-load bounds with lower > upper are refused with their key.
    let text = std::fs::read_to_string(&hand).unwrap().replacen(
        "preload_rad = \"theta0_imcp_rad\"",
        "preload_rad = \"theta0_imcp_rad\", preload_bounds_rad = [0.5, 0.2]",
        1,
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let (code, _, err) = cli(&["preload", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("preload_bounds_rad"), "{err}");
}

/// A step that would make a grid past its limit,
/// or one that is not a number, is refused by name before anything is
/// allocated (1e-12 aborted on a 6.4 TB allocation, 5e-324 panicked, NaN
/// silently became 0.01); pre-load bounds are two finite angles within one
/// turn (1e308 passed validation and made `preload` panic; a third number
/// was ignored). The same through a script's `preload()`.
#[test]
fn preload_steps_and_bounds_are_refused_before_any_work() {
    let hand = repo()
        .join("hands/anthropomorphic16.toml")
        .display()
        .to_string();
    for step in ["1e-12", "5e-324", "1e-9", "0", "-0.01", "2", "nan", "inf"] {
        let arg = format!("--step={step}");
        let (code, _, err) = cli(&["preload", &hand, &arg]);
        assert_eq!(code, 2, "{step}: {err}");
        assert!(
            err.contains("--step") && err.contains("step"),
            "{step}: {err}"
        );
    }
    let (code, _, err) = cli(&["preload", &hand, "--step", "1e-6"]);
    assert_eq!(code, 0, "{err}");
    let dir = temp_dir("preload-bounds");
    let fixture =
        std::fs::read_to_string(repo().join("tests/fixtures/two_finger_pinch.toml")).unwrap();
    for bounds in [
        "[0.0, 1e308]",
        "[0.0, 1e9]",
        "[0.0, 0.5, 0.9]",
        "[0.5]",
        "[0.6, 0.1]",
        "[-7.0, 0.0]",
    ] {
        let text = fixture.replacen(
            "spring_nm_per_rad = \"k\" }",
            &format!("spring_nm_per_rad = \"k\", preload_bounds_rad = {bounds} }}"),
            1,
        );
        let f = dir.join("hand.toml");
        std::fs::write(&f, text).unwrap();
        let (code, _, err) = cli(&["hand", "validate", f.to_str().unwrap()]);
        assert_eq!(code, 2, "{bounds}: {err}");
        assert!(
            err.contains("fingers[0].joints[0].preload_bounds_rad") && err.contains("within ±2π"),
            "{bounds}: {err}"
        );
        let (code, _, err) = cli(&["preload", f.to_str().unwrap()]);
        assert_eq!(code, 2, "{bounds}: {err}");
    }
    // A script's preload(): an error with its position, no abort.
    let (code, err) = run_script(
        "preload-script",
        &format!("let h = load_hand({hand:?});\npreload(h, #{{}}, #{{ step: 1e-12 }});\n"),
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("1e-6 ≤ step ≤ 1"), "{err}");
}

/// The grid breaks ties toward the smallest total
/// pre-load, as the QP's polish does (it had kept the first grid point of
/// a tie: 4.96 rad against the QP's 4.30 on the power grasp at the same
/// objective). Exhaustive, the grid's total is never above the QP's (the
/// QP's polish is local: on the cylindrical grasp it stops at 5.82 rad
/// where the grid finds 2.31 rad at the same objective).
#[test]
fn the_grid_breaks_ties_toward_the_smallest_total_preload() {
    let hand = repo()
        .join("hands/anthropomorphic16.toml")
        .display()
        .to_string();
    let solve = |grasp: &str, method: &str| -> (f64, f64) {
        let (code, out, err) = cli(&[
            "preload", &hand, "--grasp", grasp, "--method", method, "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let d: Value = serde_json::from_str(&out).unwrap();
        let total = d["theta0"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_f64().unwrap())
            .sum();
        (d["objective"].as_f64().unwrap(), total)
    };
    for g in ["power", "cylindrical", "precision", "pinch", "oblique"] {
        let (qq, tq) = solve(g, "qp");
        let (qg, tg) = solve(g, "grid");
        // Equal up to the tie tolerance (1e-12 of the objective's scale at
        // the start of the search: here at most 1e-10 of the optimum).
        assert!((qq - qg).abs() <= 1e-9 * qq, "{g}: {qq} vs {qg}");
        assert!(tg <= tq + 1e-9, "{g}: grid total {tg} above the QP's {tq}");
    }
    let (_, t) = solve("power", "grid");
    assert!((t - 4.30).abs() < 1e-9, "{t}");
}

/// A long grid search reports its progress and an
/// estimate of the time left (a bar on a terminal, lines otherwise), and
/// the answer is the same as without it (stdout holds the JSON alone).
#[test]
fn a_long_grid_search_reports_progress_and_an_estimate() {
    let h = repo().join("hands/anthropomorphic16.toml");
    let h = h.to_str().unwrap();
    let (code, out, err) = cli(&["preload", h, "--method", "grid", "--json"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("grid ")).collect();
    assert_eq!(lines.len(), 10, "{err}");
    assert!(lines.iter().all(|l| l.contains("eta")), "{err}");
    let last: Vec<&str> = lines[9].split_whitespace().collect();
    let (done, total) = last[1].split_once('/').unwrap();
    assert_eq!(done, total, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v["grid_points"].as_u64().unwrap(),
        total.parse::<u64>().unwrap()
    );
    // A small search stays quiet.
    let (code, _, err) = cli(&["preload", h, "--method", "grid", "--step", "0.05"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
}
