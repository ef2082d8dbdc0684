// The coupling ratios of an Inspire-like hand: the Inspire RH56's linkages
// couple each finger's intermediate joint to its proximal one (index and
// middle 1.064, thumb 1.334 and 0.667). Which ratios make its precision and
// pinch grasps most robust? Maximise the smaller of the two grasps' PGR
// (margin form) over the four ratios, by simulated annealing. The postures
// stay those of hands/inspire_rh56.toml (the article's convention: a
// design changes the actuation, not the grasp).
//
//   handopt run scripts/inspire_coupling.rhai --seed 1

fn grasps() { ["precision", "pinch"] }

let hand = load_hand("../hands/inspire_rh56.toml");

let space = design_space();
space.float("c_index", 0.5, 2.0, 0.01);
space.float("c_middle", 0.5, 2.0, 0.01);
space.float("c_thumb_intermediate", 0.5, 2.0, 0.01);
space.float("c_thumb_distal", 0.3, 1.5, 0.01);

fn objective(d, ctx) {
    let pgr = [];
    for g in grasps() { pgr.push(metric(ctx.hand, g, "pgr_margin", d)); }
    #{ value: -min_of(pgr), report: #{ precision: pgr[0], pinch: pgr[1] } }
}

fn fixed(x, digits) {
    let f = 10.0 ** digits;
    ((x * f).round() / f).to_string()
}

fn row(ctx, label, d) {
    let p = metric(ctx.hand, "precision", "pgr_margin", d);
    let q = metric(ctx.hand, "pinch", "pgr_margin", d);
    `| ${label} | ${fixed(d.c_index, 2)} | ${fixed(d.c_middle, 2)} | ${fixed(d.c_thumb_intermediate, 2)} | ${fixed(d.c_thumb_distal, 2)} | ${fixed(p, 4)} | ${fixed(q, 4)} |
`
}

fn finish(best, ctx) {
    let urdf = #{ c_index: 1.06399, c_middle: 1.06399, c_thumb_intermediate: 1.334, c_thumb_distal: 0.667 };
    let md = "# Coupling ratios of an Inspire-like hand\n\n";
    md += "| design | c_index | c_middle | c_thumb_intermediate | c_thumb_distal | PGR precision | PGR pinch |\n";
    md += "|---|---:|---:|---:|---:|---:|---:|\n";
    md += row(ctx, "URDF (Inspire RH56)", urdf);
    md += row(ctx, "best found", best);
    #{ markdown: md }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: simulated_annealing(#{ batch: 8, init: 8 }),
    budget: 300,
    objectives: ["minus_min_pgr_margin"],
    context: #{ hand: hand },
    finish: "finish",
});
