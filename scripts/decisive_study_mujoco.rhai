// The decisive study's MuJoCo conditions, rerun (issue 35): the plan of
// scripts/decisive_study.rhai, unchanged — the same space, seeds and
// hypercube, so the same designs; the same pre-loads, measures, outcome,
// rows and rule (`handopt physics-stats`) — run again with the MuJoCo
// worker that holds the object by a fixed twin (docs/physics.md, "The
// model"). The study's own MuJoCo rows were run with a worker that made the
// held object 10^4 times heavier and let it touch the palm; they stay
// committed, reported without a verdict. That script is pinned (its hash is
// in the committed manifests), so this one is its copy with the two rapier
// conditions taken out; written and committed before its run.
//
//   handopt run scripts/decisive_study_mujoco.rhai --seed 1 [--shard K/N]   # discovery
//   handopt run scripts/decisive_study_mujoco.rhai --seed 2 [--shard K/N]   # confirmation
//   handopt physics-stats --discovery S1 --confirmation S2 --primary mujoco_force \
//       --judge mujoco_force --judge mujoco_stroke
//
// What changes against decisive_study.rhai: `conditions()` holds the two
// MuJoCo conditions; a design of the hypercube whose u_secondary is not
// below secondary_share() (the half the study ran in rapier alone) is not
// evaluated (no report, no rows), nor the random-pre-load arm (rapier
// only); each row's design also records the closing's locked links in
// rows.json (docs/physics.md, "Locked contacts"; rows.csv keeps the
// study's columns, which physics-stats reads). The verdict rule is the
// study's, for each MuJoCo condition; mujoco_force plays the primary's
// part in physics-stats (`--primary`), as the plan's conditions are
// judged each on its own.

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

// The two MuJoCo conditions of the study.
fn conditions() {
    [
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
        let row = #{ held: r.held, status: r.status, locked: r.closing.locked_links };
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
    // The study ran its MuJoCo conditions on this half of the plan only.
    if d.u_secondary >= secondary_share() { return #{ value: 0.0 }; }
    let base = radii_and_k(d);
    let step2 = with_step2(ctx, base);
    let all = conditions().map(|c| c.name);
    let report = #{ k_spring_nm_per_rad: d.k_spring_nm_per_rad, step2_objective: step2[1], arms: #{} };
    report.arms.step2 = arm(ctx, step2[0], all);
    // The value: minus the mean resistance of mujoco_force (the hypercube
    // ignores it).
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
    let md = "# The decisive study, MuJoCo conditions rerun: data\n\n" + designs.len() + " designs (" + ctx.named.len() + " named, the rest of the plan); "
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
