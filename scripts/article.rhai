// The article's design pipeline on its anthropomorphic hand: steps 1 and 2
// and the competing Table IV design:
//
//   handopt run scripts/article.rhai --seed 1              (2000 designs, ~1 min)
//   handopt run scripts/article.rhai --seed 1 --budget 300 (a short run)
//
// Step 1 (Algorithm 1): simulated annealing over the 15 pulley radii (whole
// mm, 5–9) and the spring stiffness (0.05–0.10 N·m/rad), minimising the
// coefficient of variation of the grasps' PGRs (`pgr_margin`, the margin form
// of Appendix B: docs/metrics.md, "A finding").
// Step 2 (Algorithms 2–3), in `finish`: the spring pre-loads of the best
// design that minimise the unbalanced joint torque before contact, by the
// exact convex solve rounded to the article's 0.01 rad (`preload`).
// Table IV, a stage (`stages/table4`, an ordinary run of its own): the
// competing design by the unbalanced torque alone, radii and stiffness by
// the same simulated annealing and budget, the pre-loads optimised exactly
// (QP) inside every evaluation. (scripts/article_table4.rhai runs it alone.)
// The run writes report.md with both designs laid out like the article's
// Tables III and IV.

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

// Table IV's objective: the unbalanced torque with the best pre-loads.
fn unbalanced(d, ctx) {
    let pre = preload(ctx.hand, hand_design(d), #{ grasps: grasps() });
    let report = #{};
    for g in pre.per_grasp { report[g.grasp] = g.unbalanced_torque; }
    #{ value: pre.objective, report: report }
}

fn fixed(x, digits) {
    let f = 10.0 ** digits;
    ((x * f).round() / f).to_string()
}

// One design as a table laid out like the article's Tables III and IV, with
// its objective values.
fn design_table(ctx, title, best) {
    let p = hand_design(best);
    let pre = preload(ctx.hand, p, #{ method: "qp", aggregate: "l2", grasps: grasps() });
    let pgrs = [];
    for g in grasps() { pgrs.push(metric(ctx.hand, g, "pgr_margin", p)); }
    let md = "## " + title + "\n\n";
    md += "| | " + joints().reduce(|s, j| s + j + " | ", "") + "\n";
    md += "|---|" + joints().reduce(|s, j| s + "---|", "") + "\n";
    md += "| pulley radius (mm) | " + joints().reduce(|s, j| s + best["r_" + j + "_mm"].to_int() + " | ", "") + "\n";
    md += "| pre-load θ0 (rad) | " + joints().reduce(|s, j| s + fixed(pre.theta0["theta0_" + j + "_rad"], 2) + " | ", "") + "\n\n";
    md += "Spring stiffness: " + fixed(best.k_spring_nm_per_rad, 4) + " N·m/rad.\n\n";
    md += "| objective | value |\n|---|---|\n";
    md += "| CV of the PGRs | " + fixed(cv(pgrs), 4) + " |\n";
    md += "| unbalanced torque Q (l2, N·m) | " + fixed(pre.objective, 5) + " |\n";
    md += "| Q at the continuous optimum (N·m) | " + fixed(pre.objective_continuous, 5) + " |\n\n";
    md += "| grasp | PGR (margin form, N) | unbalanced torque (N·m) |\n|---|---|---|\n";
    for i in 0..grasps().len() {
        md += "| " + grasps()[i] + " | " + fixed(pgrs[i], 4) + " | " + fixed(pre.per_grasp[i].unbalanced_torque, 5) + " |\n";
    }
    #{ preload: pre, pgr: pgrs, cv_pgr: cv(pgrs), markdown: md + "\n" }
}

// Validation (the article's closing simulation): each design with its
// pre-loads closes on each grasp's object with equal effort (10 N per
// tendon) in the physics engine; the force-weighted Q_eps at the end, with
// how the simulation ended; a 3-D view of each design's closings
// (view_table3.html, view_table4.html: `handopt view`'s page, played back
// from the trajectories).
fn validation(ctx, t3, t4) {
    let md = "## Validation: closing simulations at 10 N per tendon (force-weighted Q_eps)\n\n";
    md += "| design | " + grasps().reduce(|s, g| s + g + " | ", "") + "mean |\n";
    md += "|---|" + grasps().reduce(|s, g| s + "---|", "") + "---|\n";
    let means = [];
    let views = #{};
    let opts = #{ tendon_force_n: 10.0, trajectory: true };
    for pair in [["PGR design (Table III)", t3, "view_table3.html"], ["unbalanced torque (Table IV)", t4, "view_table4.html"]] {
        let d = pair[1];
        let row = "| [" + pair[0] + "](" + pair[2] + ") | ";
        let qs = [];
        // The five grasps in parallel.
        let rs = simulate(ctx.hand, grasps(), d, opts);
        for r in rs {
            qs.push(r.q_eps);
            row += fixed(r.q_eps, 4) + " (" + r.status + (if r.held { ", held" } else { "" }) + ") | ";
        }
        means.push(mean(qs));
        md += row + fixed(mean(qs), 4) + " |\n";
        views[pair[2]] = view(ctx.hand, "", d, #{ results: rs, options: opts, title: pair[0] + " closing on the five grasps" }).html;
    }
    md += "\nTwo-phase closing (the object held while the hand closes, then released), equal tendon force, hard-finger contacts (the metrics' model), no gravity, 10 s at most per phase; Q_eps of the released grasp; `held`: at rest within 2 mm and 2° of its planned pose after the release, its contacts in force closure (docs/physics.md, \"Closing simulations\"; the comparison at equal stroke is there too).\n";
    md += "Each design's name links its 3-D view: the hand closing on each object and releasing it, the engine's contact forces, the planned contacts and the grasp wrench space (`handopt view`; opens from disk in a browser).\n";
    #{ markdown: md + "\n", mean_q_eps: means, views: views }
}

fn with_preloads(ctx, best, pre) {
    let p = hand_design(best);
    for j in joints() { p["theta0_" + j + "_rad"] = pre.theta0["theta0_" + j + "_rad"]; }
    p
}

// Step 2 on step 1's design, Table IV's design from its stage, the tables.
fn finish(best, ctx) {
    let t3 = design_table(ctx, "Table III: steps 1 and 2 (CV of PGRs, then pre-loads)", best);
    let t4 = design_table(ctx, "Table IV: unbalanced torque alone", ctx.stages.table4);
    let v = validation(ctx, with_preloads(ctx, best, t3.preload), with_preloads(ctx, ctx.stages.table4, t4.preload));
    let md = "# The article's design pipeline on anthropomorphic16\n\n" + t3.markdown + t4.markdown + v.markdown;
    md += "The PGR design's CV is " + fixed(t3.cv_pgr, 4) + " against " + fixed(t4.cv_pgr, 4);
    md += " for the unbalanced-torque design; its unbalanced torque " + fixed(t3.preload.objective, 5);
    md += " N·m against " + fixed(t4.preload.objective, 5) + " N·m.\n\n";
    #{ step2: t3.preload, pgr: t3.pgr, validation: v.mean_q_eps, table4: #{ design: ctx.stages.table4, preload: t4.preload, pgr: t4.pgr }, markdown: md, files: v.views }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 2000,
    objectives: ["cv_pgr"],
    context: #{ hand: hand },
    stages: #{ table4: #{ objective: "unbalanced", objectives: ["unbalanced_torque_nm"] } },
    finish: "finish",
});
