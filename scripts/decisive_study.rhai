// The decisive study (issue 36, docs/physics.md "Do the measures predict
// the physics?"): does a grasp-quality measure predict how well the hand
// holds in physics? Its data; `handopt physics-stats` analyses them.
//
//   handopt run scripts/decisive_study.rhai --seed 1 [--shard K/N]   # discovery
//   handopt run scripts/decisive_study.rhai --seed 2 [--shard K/N]   # confirmation
//   handopt run --merge SHARD_DIRS… --out DIR                        # one sample's run
//
// The plan, written before the run:
//
// - Designs: a Latin hypercube of n_designs() designs of the bundled hand
//   (15 pulley radii 5–9 mm, the spring stiffness k 0.05–0.10 N·m/rad,
//   stratified like every variable: one design per 1/N of k's range), from
//   the run's seed: seed 1 is the discovery sample, seed 2 the
//   confirmation sample (independent plans).
// - Pre-loads: the article's step 2 for every design (`preload`, QP, the
//   L2 unbalanced torque over the five grasps): arm `step2`. The designs
//   whose `u_random` < random_share() also run with random pre-loads (the
//   hypercube's own θ0 coordinates, 0–0.8 rad): arm `random`, primary
//   condition only.
// - Conditions: effort {equal tendon force 10 N, equal stroke 6.5 mm} ×
//   engine {rapier, MuJoCo}, hard-finger contacts, two-phase closing then
//   the disturbance resistance (12 directions, cap 20 N). PRIMARY:
//   rapier at equal tendon force (the engine whose convergence
//   docs/physics.md tabulates). The three others run on the designs whose
//   `u_secondary` < secondary_share() (a stratified half of the plan).
// - Outcome: per (design, grasp) the resistance's mean over the 12
//   directions (primary) and its minimum; a release that does not rest
//   holds nothing and counts 0 (a failure is a row, never a missing one).
// - Measures per (design, arm, grasp): pgr_margin, pgr, pcr, pcr_margin,
//   q_eps, manip_volume, unbalanced_torque (lower better); per design the
//   article's objective, the CV of pgr_margin over the grasps.
// - Analysis (`handopt physics-stats`, Rust): per grasp and measure the
//   Spearman ρ and the partial Spearman ρ given k, 95 % intervals resampling
//   designs, permutation p-values Holm-adjusted over measures × grasps; a
//   measure whose relative spread within a grasp is < 1e-9 is `constant`.
//   Verdict per measure and condition: PREDICTS when, on the confirmation
//   sample, its partial-ρ interval excludes 0 with the expected sign and its
//   Holm-adjusted p < 0.05 on at least one grasp, the other grasps not
//   contradicting it (no interval excluding 0 with the other sign); NO
//   EVIDENCE otherwise.
//
// The article's Tables III and IV and handopt's two designs are scored in
// every condition by `finish` (arm `named`), marked, and kept out of the
// correlations (they are not of the plan).
//
// Written by `finish` to the run directory: rows.csv and rows.json, one row
// per (design, arm, condition, grasp).

// The sizes and shares (functions: a Rhai function sees no global).
fn n_designs() { 100 }
fn secondary_share() { 0.5 }
fn random_share() { 0.25 }
fn stroke_m() { 0.0065 }

fn grasps() { ["power", "cylindrical", "precision", "pinch", "oblique"] }
fn measures() { ["pgr_margin", "pgr", "pcr", "pcr_margin", "q_eps", "manip_volume", "unbalanced_torque"] }
fn joints() {
    ["tmcp", "tpip", "tdip", "imcp", "ipip", "idip", "mmcp", "mpip", "mdip",
     "rmcp", "rpip", "rdip", "lmcp", "lpip", "ldip"]
}

// The four conditions; the first is the primary one.
fn conditions() {
    [
        #{ name: "rapier_force", engine: "rapier", effort: "tendon_force", opts: #{ resist: true } },
        #{ name: "rapier_stroke", engine: "rapier", effort: "stroke", opts: #{ resist: true, stroke_m: stroke_m() } },
        #{ name: "mujoco_force", engine: "mujoco", effort: "tendon_force", opts: #{ resist: true, engine: "mujoco" } },
        #{ name: "mujoco_stroke", engine: "mujoco", effort: "stroke", opts: #{ resist: true, engine: "mujoco", stroke_m: stroke_m() } },
    ]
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
space.float("u_secondary", 0.0, 1.0);
space.float("u_random", 0.0, 1.0);

// The hand file's parameters of a point of the space (radii in metres),
// without pre-loads.
fn radii_and_k(d) {
    let p = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad };
    for j in joints() {
        p["r_" + j + "_m"] = d["r_" + j + "_mm"] / 1000.0;
    }
    p
}

// The design with the pre-loads of step 2 (and the step's objective).
fn with_step2(ctx, p) {
    let pre = preload(ctx.hand, p, #{ grasps: grasps() });
    let q = p;
    for j in joints() {
        let key = "theta0_" + j + "_rad";
        q[key] = pre.theta0[key];
    }
    [q, pre.objective]
}

// One condition's simulations of design p: per grasp what the physics did.
fn physics(ctx, p, c) {
    let sims = simulate(ctx.hand, grasps(), p, c.opts);
    let out = #{};
    let k = 0;
    for g in grasps() {
        let r = sims[k];
        let row = #{ held: r.held, status: r.status };
        if r.resist == () {
            row.rested = false;
            row.resist_min = 0.0;
            row.resist_mean = 0.0;
            row.why = r.resist_reason;
        } else {
            row.rested = true;
            row.resist_min = r.resist.min;
            row.resist_mean = r.resist.mean;
            row.slip_min = r.resist.slip_min;
            row.slip_mean = r.resist.slip_mean;
            row.limits = r.resist.limits;
        }
        out[g] = row;
        k += 1;
    }
    out
}

// The measures of design p per grasp.
fn scores(ctx, p) {
    let out = #{};
    for g in grasps() {
        let row = #{};
        for m in measures() {
            row[m] = metric(ctx.hand, g, m, p);
        }
        out[g] = row;
    }
    out
}

// One arm of a design: its parameters, measures and the physics of the
// conditions asked.
fn arm(ctx, p, which) {
    let out = #{ design: p, measures: scores(ctx, p), physics: #{} };
    for c in conditions() {
        if which.contains(c.name) {
            out.physics[c.name] = physics(ctx, p, c);
        }
    }
    out
}

fn objective(d, ctx) {
    let base = radii_and_k(d);
    let step2 = with_step2(ctx, base);
    let all = conditions().map(|c| c.name);
    let which = if d.u_secondary < secondary_share() { all } else { [all[0]] };
    let report = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad, step2_objective: step2[1], arms: #{} };
    report.arms.step2 = arm(ctx, step2[0], which);
    if d.u_random < random_share() {
        let p = base;
        for j in joints() {
            let key = "theta0_" + j + "_rad";
            p[key] = d[key];
        }
        report.arms.random = arm(ctx, p, [all[0]]);
    }
    // The value: minus the mean resistance of the primary condition (the
    // hypercube ignores it; the run's "best" is the design that resists most).
    let v = [];
    for g in grasps() { v.push(report.arms.step2.physics[all[0]][g].resist_mean); }
    #{ value: -mean(v), report: report }
}

fn num(x) { if x == () { "" } else { x.to_string() } }

// Every (design, arm, condition, grasp) row as CSV.
fn csv(designs) {
    let s = "design,arm,engine,effort,condition,grasp,k_spring_nm_per_rad,held,rested,status,resist_min,resist_mean,slip_min,slip_mean,limit_slip,limit_compliance,limit_cap,limit_diverged";
    for m in measures() { s += "," + m; }
    s += "\n";
    for d in designs {
        for a in d.arms.keys() {
            let arm = d.arms[a];
            for c in conditions() {
                if !arm.physics.contains(c.name) { continue; }
                for g in grasps() {
                    let r = arm.physics[c.name][g];
                    s += d.label + "," + a + "," + c.engine + "," + c.effort + "," + c.name + "," + g + "," + d.k + ",";
                    s += r.held + "," + r.rested + "," + r.status + "," + r.resist_min + "," + r.resist_mean + ",";
                    s += num(r.slip_min) + "," + num(r.slip_mean) + ",";
                    if r.limits == () { s += ",,,"; } else {
                        s += r.limits.slip + "," + r.limits.compliance + "," + r.limits.cap + "," + r.limits.diverged;
                    }
                    for m in measures() { s += "," + num(arm.measures[g][m]); }
                    s += "\n";
                }
            }
        }
    }
    s
}

fn finish(best, ctx) {
    let designs = [];
    let all = conditions().map(|c| c.name);
    for n in ctx.named {
        designs.push(#{ label: n[0], k: n[1].k_spring_nm_per_rad, arms: #{ named: arm(ctx, n[1], all) } });
    }
    let i = 1;
    for e in ctx.evaluations {
        if e.report != () {
            designs.push(#{ label: "lhs " + i, k: e.report.k_spring_nm_per_rad, arms: e.report.arms });
        }
        i += 1;
    }
    let md = "# The decisive study: data\n\n" + designs.len() + " designs (" + ctx.named.len() + " named, the rest of the plan); "
        + "rows.csv holds one row per (design, arm, condition, grasp). Analysis: `handopt physics-stats`.\n";
    #{ markdown: md, files: #{ "rows.csv": csv(designs), "rows.json": #{ designs: designs }.to_json() } }
}

study(#{
    space: space,
    objective: "objective",
    optimiser: latin_hypercube(#{ n: n_designs(), batch: 2 }),
    budget: n_designs(),
    context: #{ hand: hand, named: named },
    finish: "finish",
});
