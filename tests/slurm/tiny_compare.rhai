// A two-objective comparison small enough for the Slurm smoke test.
fn grasps() { ["precision", "pinch"] }
let hand = load_hand("../../hands/anthropomorphic16.toml");
let space = design_space();
space.integer("r_imcp_mm", 5, 9, 1);
space.integer("r_ipip_mm", 5, 9, 1);
space.float("k_spring_nm_per_rad", 0.05, 0.10);
fn to_hand(d, ctx) {
    #{ r_imcp_m: d.r_imcp_mm / 1000.0, r_ipip_m: d.r_ipip_mm / 1000.0,
       k_spring_nm_per_rad: d.k_spring_nm_per_rad }
}
fn pgrs(d, ctx) { let p = to_hand(d, ctx); grasps().map(|g| metric(ctx.hand, g, "pgr_margin", p)) }
fn cv_pgr(d, ctx) { cv(pgrs(d, ctx)) }
fn mean_pgr(d, ctx) { -mean(pgrs(d, ctx)) }
compare(#{ space: space, objectives: #{ cv_pgr: "cv_pgr", mean_pgr: "mean_pgr" },
  optimiser: simulated_annealing(#{ batch: 4, init: 4 }), budget: 8,
  context: #{ hand: hand }, hand: hand, grasps: grasps(), hand_design: "to_hand" });
