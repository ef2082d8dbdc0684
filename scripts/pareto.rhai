// The Pareto front of two objectives of step 1 by NSGA-II: the spread of
// the grasps' PGRs (coefficient of variation, minimised) against their
// mean (maximised, so its negative is minimised). Writes pareto.svg and
// the front in report.json.
//
//   handopt run scripts/pareto.rhai --seed 1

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

fn objective(d, ctx) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    let v = [];
    let report = #{};
    for g in grasps() {
        let x = metric(ctx.hand, g, "pgr_margin", p);
        v.push(x);
        report[g] = x;
    }
    #{ value: [cv(v), -mean(v)], report: report }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: nsga2(#{ population: 24 }),
    budget: 480,
    objectives: ["cv_pgr", "minus_mean_pgr"],
    context: #{ hand: hand },
});
