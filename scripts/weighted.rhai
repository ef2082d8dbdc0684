// A weighted multi-objective variant of step 1: maximise a weighted sum of
// the mean PGR (margin form) of the four feasible grasps and the mean PCR
// of the two fingertip grasps, each normalised by its value at the hand
// file's design, by simulated annealing.
//
//   handopt run scripts/weighted.rhai --seed 1

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
fn tips() { ["precision", "pinch"] }
fn weights() { [0.7, 0.3] }
fn joints() {
    ["tmcp", "tpip", "tdip", "imcp", "ipip", "idip", "mmcp", "mpip", "mdip",
     "rmcp", "rpip", "rdip", "lmcp", "lpip", "ldip"]
}

fn hand_design(d) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    p
}

fn means(h, p) {
    let pgr = [];
    for g in grasps() { pgr.push(metric(h, g, "pgr_margin", p)); }
    let pcr = [];
    for g in tips() { pcr.push(metric(h, g, "pcr", p)); }
    [mean(pgr), mean(pcr)]
}

let hand = load_hand("../hands/anthropomorphic16.toml");
// Normalisation: the hand file's own design (empty map = file defaults).
let reference = means(hand, #{});

let space = design_space();
for j in joints() {
    space.integer("r_" + j + "_mm", 5, 9, 1);
}
space.float("k_spring_nm_per_rad", 0.05, 0.10);

fn objective(d, ctx) {
    let m = means(ctx.hand, hand_design(d));
    let score = weighted_sum([m[0] / ctx.reference[0], m[1] / ctx.reference[1]], weights());
    #{ value: -score, report: #{ mean_pgr: m[0], mean_pcr: m[1], score: score } }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 400,
    objectives: ["minus_weighted_score"],
    context: #{ hand: hand, reference: reference },
});
