// Sensitivity of each grasp's PGR (margin form) to each design variable
// around the hand file's design (all radii 7 mm, springs 0.075 N·m/rad):
// one variable at a time over its range, the others held. Writes
// sensitivity.svg (one panel per variable, one line per grasp) and
// sensitivity.json in the run directory. The evidence that step 1 is not
// a flat problem.
//
//   handopt run scripts/sensitivity.rhai

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
fn joints() {
    ["tmcp", "tpip", "tdip", "imcp", "ipip", "idip", "mmcp", "mpip", "mdip",
     "rmcp", "rpip", "rdip", "lmcp", "lpip", "ldip"]
}

let hand = load_hand("../hands/anthropomorphic16.toml");
let space = design_space();
let base = #{ k_spring_nm_per_rad: 0.075 };
for j in joints() {
    space.integer("r_" + j + "_mm", 5, 9, 1);
    base["r_" + j + "_mm"] = 7;
}
space.float("k_spring_nm_per_rad", 0.05, 0.10);

fn objective(d, ctx) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    let report = #{};
    let values = [];
    for g in grasps() {
        let v = metric(ctx.hand, g, "pgr_margin", p);
        report[g] = v;
        values.push(v);
    }
    #{ value: cv(values), report: report }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: sweep(#{ base: base, points: 6 }),
    budget: 1000,
    objectives: ["cv_pgr"],
    context: #{ hand: hand },
});
