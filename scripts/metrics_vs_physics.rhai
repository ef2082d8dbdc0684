// Does the quality measure predict the physics? (docs/physics.md)
//
//   handopt run scripts/metrics_vs_physics.rhai --seed 1 [--budget N]
//
// Scores the article's two designs (Tables III and IV), handopt's two
// (hands/designs/handopt_*.toml) and N seeded random designs of the same
// space (default 20: pulley radii 5–9 mm, spring 0.05–0.10 N·m/rad,
// pre-loads 0–0.8 rad) on every grasp of the bundled hand twice: by the
// model's measures (pgr_margin, pgr, pcr, pcr_margin, q_eps, the unbalanced
// torque) and by the simulated disturbance resistance (`simulate` with
// `resist: true`: the largest load held in 12 directions after the
// release; its min and mean). Then, per measure, Spearman's rank
// correlation with the resistance over the designs within each grasp and
// pooled over all (design, grasp) rows, with a 95 % bootstrap interval.
//
// Written to the run directory: report.md (the table), metrics_vs_physics.json
// {"designs": [...], "spearman": {"<measure>": {"pooled", "ci", "per_grasp"}},
// "spearman_mean": …}, metrics_vs_physics.csv (every design × grasp row) and
// one scatter plot per measure (scatter_<measure>.svg, a colour per grasp).
// A grasp whose release does not rest holds nothing: its resistance counts
// as 0 in every correlation and mean (a failure is a result, never a missing
// row); the tables say how many such rows there are and the CSV says why.

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
fn measures() { ["pgr_margin", "pgr", "pcr", "pcr_margin", "q_eps", "unbalanced_torque"] }
fn joints() {
    ["tmcp", "tpip", "tdip", "imcp", "ipip", "idip", "mmcp", "mpip", "mdip",
     "rmcp", "rpip", "rdip", "lmcp", "lpip", "ldip"]
}

let hand = load_hand("../hands/anthropomorphic16.toml");
let named = [
    ["article Table III", load_design("../hands/designs/article_table3.toml")],
    ["article Table IV", load_design("../hands/designs/article_table4.toml")],
    ["handopt PGR", load_design("../hands/designs/handopt_pgr.toml")],
    ["handopt torque", load_design("../hands/designs/handopt_torque.toml")],
];

let space = design_space();
for j in joints() {
    space.integer("r_" + j + "_mm", 5, 9, 1);
}
space.float("k_spring_nm_per_rad", 0.05, 0.10);
for j in joints() {
    space.float("theta0_" + j + "_rad", 0.0, 0.8);
}

// The hand file's parameters of a point of the space (radii in metres).
fn hand_design(d) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
        p["theta0_" + j + "_rad"] = d["theta0_" + j + "_rad"];
    }
    p
}

// One design's rows: per grasp every measure and the simulated resistance.
fn score(ctx, p) {
    rows(ctx, p, simulate(ctx.hand, grasps(), p, #{ resist: true }))
}

// The rows of design p from its simulations (one per grasp, in order).
fn rows(ctx, p, sims) {
    let rows = #{};
    let k = 0;
    for g in grasps() {
        let row = #{};
        for m in measures() {
            row[m] = metric(ctx.hand, g, m, p);
        }
        let r = sims[k];
        row.held = r.held;
        row.release = if r.release == () { r.status } else { r.release.status };
        if r.resist == () {
            row.resist_min = 0.0;
            row.resist_mean = 0.0;
            row.rested = false;
            row.why = r.resist_reason;
        } else {
            row.resist_min = r.resist.min;
            row.resist_mean = r.resist.mean;
            row.rested = true;
        }
        rows[g] = row;
        k += 1;
    }
    rows
}

// The value (lowest best): minus the mean over grasps of the resistance
// means, so the run's "best" is the design that resists most.
fn objective(d, ctx) {
    let rows = score(ctx, hand_design(d));
    let v = [];
    for g in grasps() { v.push(rows[g].resist_mean); }
    #{ value: -mean(v), report: rows }
}

fn fixed(x, n) {
    if x == () { return "—"; }
    let p = 10.0 ** n;
    let s = (x * p).round() / p;
    s.to_string()
}

// Spearman of one measure against one resistance, pooled and per grasp.
fn correlate(designs, m, target) {
    let xs = [];
    let ys = [];
    let per = #{};
    let failed = 0;
    for g in grasps() {
        let gx = [];
        let gy = [];
        for d in designs {
            let row = d.rows[g];
            gx.push(row[m]);
            gy.push(row[target]);
            if !row.rested { failed += 1; }
        }
        per[g] = spearman(gx, gy);
        xs += gx;
        ys += gy;
    }
    #{ pooled: spearman(xs, ys), ci: spearman_ci(xs, ys, 2000, 1), per_grasp: per, n: xs.len(), failed: failed }
}

fn table(title, s) {
    let md = "### " + title + "\n\n| measure | pooled ρ | 95 % CI | rows (failed releases, as 0) | ";
    for g in grasps() { md += g + " | "; }
    md += "\n|---|---|---|---|";
    for g in grasps() { md += "---|"; }
    md += "\n";
    for m in measures() {
        let c = s[m];
        let ci = if c.ci == () { "—" } else { "[" + fixed(c.ci[0], 2) + ", " + fixed(c.ci[1], 2) + "]" };
        md += "| " + m + " | " + fixed(c.pooled, 3) + " | " + ci + " | " + c.n + " (" + c.failed + ") | ";
        for g in grasps() { md += fixed(c.per_grasp[g], 2) + " | "; }
        md += "\n";
    }
    md + "\n"
}

fn csv(designs) {
    let s = "design,grasp," + measures().reduce(|a, m| a + m + ",", "") + "resist_min_n,resist_mean_n,rested,held,release,why\n";
    for d in designs {
        for g in grasps() {
            let r = d.rows[g];
            s += d.label + "," + g + ",";
            for m in measures() { s += r[m].to_string() + ","; }
            let q = |x| if x == () { "" } else { x.to_string() };
            s += q.call(r.resist_min) + "," + q.call(r.resist_mean) + "," + r.rested + "," + r.held + "," + r.release + ",";
            s += (if r.why == () { "" } else { r.why.replace(",", ";") }) + "\n";
        }
    }
    s
}

fn scatter(designs, m) {
    let groups = #{};
    for g in grasps() {
        let pts = [];
        for d in designs {
            let r = d.rows[g];
            pts.push([r[m], r.resist_min]);
        }
        groups[g] = pts;
    }
    #{ file: "scatter_" + m + ".svg", title: m + " against the simulated resistance (min over 12 directions)",
       x_label: m, y_label: "resistance, min (N)", groups: groups }
}

fn finish(best, ctx) {
    // The named designs' simulations in one pool: every (design, grasp) at once.
    let sims = simulate(ctx.hand, grasps(), ctx.named.map(|n| n[1]), #{ resist: true });
    let designs = [];
    for k in 0..ctx.named.len() {
        let n = ctx.named[k];
        designs.push(#{ label: n[0], design: n[1], rows: rows(ctx, n[1], sims[k]) });
    }
    let k = 1;
    for e in ctx.evaluations {
        if e.report != () {
            designs.push(#{ label: "random " + k, design: hand_design(e.design), rows: e.report });
        }
        k += 1;
    }
    let s_min = #{};
    let s_mean = #{};
    for m in measures() {
        s_min[m] = correlate(designs, m, "resist_min");
        s_mean[m] = correlate(designs, m, "resist_mean");
    }
    let md = "# Do the model's measures predict the simulated resistance?\n\n";
    md += "" + designs.len() + " designs (the article's two, handopt's two, " + (designs.len() - 4) + " random) × 5 grasps of anthropomorphic16; ";
    md += "Spearman's ρ of each measure against the disturbance resistance of the closing simulation (10 N per tendon, the largest load held along 12 directions), pooled over (design, grasp) rows with a 95 % bootstrap interval (2000 resamples), and within each grasp over the designs. The unbalanced torque is better when lower: a useful torque has ρ < 0.\n\n";
    md += table("Against the weakest direction (resistance min)", s_min);
    md += table("Against the mean over directions", s_mean);
    md += "## Per design (mean over grasps; a failed release counts 0)\n\n| design | resist min | resist mean | failed releases | mean pgr_margin | mean q_eps |\n|---|---|---|---|---|---|\n";
    for d in designs {
        let a = [];
        let b = [];
        let c = [];
        let q = [];
        let failed = 0;
        for g in grasps() {
            let r = d.rows[g];
            c.push(r.pgr_margin);
            q.push(r.q_eps);
            a.push(r.resist_min);
            b.push(r.resist_mean);
            if !r.rested { failed += 1; }
        }
        md += "| " + d.label + " | " + fixed(mean(a), 3) + " | " + fixed(mean(b), 3) + " | " + failed + " | " + fixed(mean(c), 3) + " | " + fixed(mean(q), 4) + " |\n";
    }
    let plots = [];
    for m in measures() { plots.push(scatter(designs, m)); }
    let doc = #{ designs: designs.map(|d| #{ label: d.label, design: d.design }), spearman: s_min, spearman_mean: s_mean };
    #{ markdown: md,
       files: #{ "metrics_vs_physics.json": doc.to_json(), "metrics_vs_physics.csv": csv(designs) },
       scatter: plots,
       spearman: s_min }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: random_sample(#{ batch: 4 }),
    budget: 20,
    objectives: ["minus_mean_resistance"],
    finish: "finish",
    context: #{ hand: hand, named: named },
});
