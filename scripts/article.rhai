// The article's method on its anthropomorphic hand, steps 1 and 2:
//
//   handopt run scripts/article.rhai --seed 1              (2000 designs, ~1 min)
//   handopt run scripts/article.rhai --seed 1 --budget 300 (a short run)
//
// Step 1 (Algorithm 1): simulated annealing over the 15 pulley radii (whole
// mm, 5–9) and the spring stiffness (0.05–0.10 N·m/rad), minimising the
// coefficient of variation of the grasps' PGRs (`pgr_margin`, the margin form
// of Appendix B: README, "A finding").
// Step 2 (Algorithms 2–3), in `finish`: the spring pre-loads of the best
// design that minimise the unbalanced joint torque before contact, by the
// exact convex solve rounded to the article's 0.01 rad (`preload`).
// The run writes report.md with the design laid out like the article's
// Table III. The unbalanced-torque-only design (Table IV) is
// scripts/article_table4.rhai.

fn grasps() { ["power", "cylindrical", "precision", "pinch"] }
fn joints() {
    ["tmcp", "tpip", "tdip", "imcp", "ipip", "idip", "mmcp", "mpip", "mdip",
     "rmcp", "rpip", "rdip", "lmcp", "lpip", "ldip"]
}

let hand = load_hand("../hands/anthropomorphic16.toml");

let space = design_space();
for j in joints() {
    space.integer("r_" + j + "_mm", 5, 9, 1);
}
space.float("k_spring_nm_per_rad", 0.05, 0.10);

fn hand_design(d) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    p
}

fn objective(d, ctx) {
    let p = hand_design(d);
    let values = [];
    let report = #{};
    for g in grasps() {
        let v = metric(ctx.hand, g, "pgr_margin", p);
        values.push(v);
        report[g] = v;
    }
    #{ value: cv(values), report: report }
}

fn fixed(x, digits) {
    let f = 10.0 ** digits;
    ((x * f).round() / f).to_string()
}

// Step 2 and the tables.
fn finish(best, ctx) {
    let p = hand_design(best);
    let pre = preload(ctx.hand, p, #{ method: "qp", aggregate: "l2", grasps: grasps() });
    let pgrs = [];
    for g in grasps() { pgrs.push(metric(ctx.hand, g, "pgr_margin", p)); }
    let md = "# The article's steps 1 and 2 on anthropomorphic16\n\n";
    md += "Design of step 1 (radii, stiffness) and step 2 (pre-loads), laid out like the article's Table III.\n\n";
    md += "| | " + joints().reduce(|s, j| s + j + " | ", "") + "\n";
    md += "|---|" + joints().reduce(|s, j| s + "---|", "") + "\n";
    md += "| pulley radius (mm) | " + joints().reduce(|s, j| s + best["r_" + j + "_mm"].to_int() + " | ", "") + "\n";
    md += "| pre-load θ0 (rad) | " + joints().reduce(|s, j| s + fixed(pre.theta0["theta0_" + j + "_rad"], 2) + " | ", "") + "\n\n";
    md += "Spring stiffness: " + fixed(best.k_spring_nm_per_rad, 4) + " N·m/rad.\n\n";
    md += "| objective | value |\n|---|---|\n";
    md += "| CV of the PGRs (step 1) | " + fixed(cv(pgrs), 4) + " |\n";
    md += "| unbalanced torque Q (step 2, l2, N·m) | " + fixed(pre.objective, 5) + " |\n";
    md += "| Q at the continuous optimum (N·m) | " + fixed(pre.objective_continuous, 5) + " |\n\n";
    md += "| grasp | PGR (margin form) |\n|---|---|\n";
    for i in 0..grasps().len() { md += "| " + grasps()[i] + " | " + fixed(pgrs[i], 4) + " |\n"; }
    md += "\n| grasp | unbalanced torque (N·m) |\n|---|---|\n";
    for g in pre.per_grasp { md += "| " + g.grasp + " | " + fixed(g.unbalanced_torque, 5) + " |\n"; }
    md += "\nValidation in a physics engine (the article's closing simulation and force-weighted Q_eps): not in handopt yet.\n";
    #{ step2: pre, pgr: pgrs, markdown: md }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 2000,
    objectives: ["cv_pgr"],
    context: #{ hand: hand },
    finish: "finish",
});
