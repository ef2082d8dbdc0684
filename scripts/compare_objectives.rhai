// Which grasp-quality objective gives the best hand? Five objectives over the
// article's step-1 design space (15 pulley radii, 5–9 mm, and the spring
// stiffness), each optimised by the same simulated annealing, budget and
// seeds, then every best design scored on one panel:
//
//   handopt compare scripts/compare_objectives.rhai --seeds 1,2,3
//
// Objectives are minimised: the ones to maximise return their negative.
// PGR is the margin form (pgr_margin, N), as in the article's step 1.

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

// The hand file's parameters of a design: radii in metres.
fn hand_design(d) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    p
}
fn to_hand(d, ctx) { hand_design(d) }

fn pgrs(d, ctx) {
    let p = hand_design(d);
    grasps().map(|g| metric(ctx.hand, g, "pgr_margin", p))
}

// The article's objective: the CV of the grasps' PGRs.
fn cv_pgr(d, ctx) { cv(pgrs(d, ctx)) }
// The mean PGR, maximised.
fn mean_pgr(d, ctx) { -mean(pgrs(d, ctx)) }
// The worst grasp's PGR, maximised.
fn min_pgr(d, ctx) { -min_of(pgrs(d, ctx)) }
// A weighted sum: mean PGR (N, scaled by 1/10) and mean Q_eps (dimensionless).
fn pgr_and_q(d, ctx) {
    let p = hand_design(d);
    let q = grasps().map(|g| metric(ctx.hand, g, "q_eps", p));
    -(mean(pgrs(d, ctx)) / 10.0 + mean(q))
}
// The article's step-2 criterion as a design objective (its Table IV): the
// unbalanced torque with the pre-loads optimised exactly (QP) per design.
fn unbalanced(d, ctx) {
    preload(ctx.hand, hand_design(d), #{ grasps: grasps() }).objective
}

compare(#{
    space: space,
    objectives: #{
        cv_pgr: "cv_pgr",
        mean_pgr: "mean_pgr",
        min_pgr: "min_pgr",
        pgr_and_q: "pgr_and_q",
        unbalanced_torque: "unbalanced",
    },
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 500,
    context: #{ hand: hand },
    hand: hand,
    grasps: grasps(),
    hand_design: "to_hand",
});
