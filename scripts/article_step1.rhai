// The article's step 1 (Algorithm 1): choose the 15 pulley radii (whole mm,
// 5–9 mm) and the joint-spring stiffness (0.05–0.10 N·m/rad) that minimise
// the coefficient of variation of the grasps' PGRs, by simulated annealing.
//
//   handopt run scripts/article_step1.rhai --seed 1
//
// PGR here is the margin form of the article's Appendix B (`pgr_margin`):
// the barrier form (`pgr`) does not depend on the transmission on these
// grasps (docs/metrics.md, "A finding"). All five grasps, the oblique one re-posed
// on the palm (hands/tools/anthropomorphic_postures.py). Edit grasps() to
// change that.
//
// Rhai functions see only their arguments, so the study's constants are
// functions too.

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
fn pgr_metric() { "pgr_margin" }
// Joint → hand-file parameter suffix, in the order of the article's Table III.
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

// The hand file's parameters for a design: radii in metres.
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
        let v = metric(ctx.hand, g, pgr_metric(), p);
        values.push(v);
        report[g] = v;
    }
    #{ value: cv(values), report: report }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 2000,
    objectives: ["cv_pgr"],
    context: #{ hand: hand },
});
