// The article's competing design (its Table IV): pulley radii and spring
// stiffness chosen by the unbalanced-torque criterion alone, with the
// pre-loads optimised exactly inside every evaluation (the convex solve of
// `preload`, rounded to 0.01 rad), by the same simulated annealing and
// budget as step 1 (scripts/article.rhai):
//
//   handopt run scripts/article_table4.rhai --seed 1
//
// The convergence plot is the article's Fig. 8 (unbalanced torque and the
// design variables over the evaluations); report.md lays the design out like
// Table IV.

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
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
    let pre = preload(ctx.hand, hand_design(d), #{ grasps: grasps() });
    let report = #{};
    for g in pre.per_grasp { report[g.grasp] = g.unbalanced_torque; }
    #{ value: pre.objective, report: report }
}

fn fixed(x, digits) {
    let f = 10.0 ** digits;
    ((x * f).round() / f).to_string()
}

fn finish(best, ctx) {
    let p = hand_design(best);
    let pre = preload(ctx.hand, p, #{ grasps: grasps() });
    let pgrs = [];
    for g in grasps() { pgrs.push(metric(ctx.hand, g, "pgr_margin", p)); }
    let md = "# The unbalanced-torque design (the article's Table IV) on anthropomorphic16\n\n";
    md += "| | " + joints().reduce(|s, j| s + j + " | ", "") + "\n";
    md += "|---|" + joints().reduce(|s, j| s + "---|", "") + "\n";
    md += "| pulley radius (mm) | " + joints().reduce(|s, j| s + best["r_" + j + "_mm"].to_int() + " | ", "") + "\n";
    md += "| pre-load θ0 (rad) | " + joints().reduce(|s, j| s + fixed(pre.theta0["theta0_" + j + "_rad"], 2) + " | ", "") + "\n\n";
    md += "Spring stiffness: " + fixed(best.k_spring_nm_per_rad, 4) + " N·m/rad.\n\n";
    md += "| objective | value |\n|---|---|\n";
    md += "| unbalanced torque Q (l2, N·m) | " + fixed(pre.objective, 5) + " |\n";
    md += "| CV of the PGRs of this design | " + fixed(cv(pgrs), 4) + " |\n";
    #{ preload: pre, pgr: pgrs, markdown: md }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 2000,
    objectives: ["unbalanced_torque_nm"],
    context: #{ hand: hand },
    finish: "finish",
});
