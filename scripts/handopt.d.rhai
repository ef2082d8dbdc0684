module static;

// handopt's study-script functions, for editors that read Rhai definition
// files. `handopt script-functions` lists the registered signatures; a test
// checks that every one of them is declared here.

// ---- hands ------------------------------------------------------------
/// Load a hand, linearised-grasp or contact-set file (path relative to the
/// script; only below the script's directory or the project root).
fn load_hand(path: String) -> Hand;
/// A design file (TOML or JSON table of parameter = value, as `--design`
/// takes) as a map; the same confinement as `load_hand`.
fn load_design(path: String) -> Map;
/// The hand's name.
fn get name(hand: Hand) -> String;
/// The path the script gave.
fn get path(hand: Hand) -> String;
/// The hand's grasp names, in file order.
fn grasps(hand: Hand) -> Array;

// ---- metrics (every registered metric, built-in or plugin) ------------
/// A metric's value for one grasp of `hand` with hand-file parameters `design`.
fn metric(hand: Hand, grasp: String, id: String, design: Map) -> f64;
/// As above, with metric parameters (`--set` keys) in `params`.
fn metric(hand: Hand, grasp: String, id: String, design: Map, params: Map) -> f64;

// ---- design tools -------------------------------------------------------
/// The spring pre-loads minimising the unbalanced joint torque for `design`
/// (the article's step 2): `opts` may hold `method` ("qp" | "grid"),
/// `aggregate` ("l2" | "sum" | "max"), `step` (rad), `grasps` (names).
/// Returns the map of `handopt preload --json`: `objective`, `theta0`, ….
fn preload(hand: Hand, design: Map, opts: Map) -> Map;

/// The closing simulation of one grasp in the physics engine (rapier3d):
/// `opts` may hold `tendon_force_n` (default 10) or instead `stroke_m` (equal
/// stroke: each actuator pulls its tendon by this many metres), `protocol` ("two_phase",
/// "fixed", "free"), `gravity`, `shake`, `open_rad` (0.3), `max_time_s`
/// (10, per phase), `dt_s`, `iterations`, `contact_hz`,
/// `damping_nms_per_rad`, `multibody`, `resist` (the disturbance
/// resistance after the release) with `resist_directions`, `resist_seed`,
/// `resist_rate_n_per_s`, `resist_cap_n`, `trajectory` (each phase's frames,
/// for `view`); other keys are refused. Returns the
/// map of one result of `handopt simulate --json`: `status`, `held`,
/// `q_eps`, `closing`, `release`, ….
fn simulate(hand: Hand, grasp: String, design: Map, opts: Map) -> Map;
/// `simulate` of several grasps at once, in parallel: one map per grasp, in order.
fn simulate(hand: Hand, grasps: Array, design: Map, opts: Map) -> Array;
/// A 3-D view (the page of `handopt view`): `grasp` "" for every grasp of
/// the hand; `opts` `results` (the maps `simulate` returned, recorded with
/// `trajectory: true` to play back), `options` (the `simulate` options
/// they were run with: the model's forces at the same effort), `title`.
/// Returns `#{ html }`: write it with `finish`'s `files`.
fn view(hand: Hand, grasp: String, design: Map, opts: Map) -> Map;

// ---- statistics -------------------------------------------------------
fn mean(xs: Array) -> f64;
/// Population standard deviation.
fn std(xs: Array) -> f64;
/// Coefficient of variation, std / mean.
fn cv(xs: Array) -> f64;
/// Spearman's rank correlation of paired samples (average ranks for ties);
/// () where undefined (fewer than 3 pairs, a constant sample).
fn spearman(xs: Array, ys: Array) -> ?;
/// Its 95 % percentile bootstrap interval [lo, hi] from `resamples`
/// resamplings of the pairs, drawn from a stream of `seed`; () where undefined.
fn spearman_ci(xs: Array, ys: Array, resamples: i64, seed: i64) -> ?;
/// The partial Spearman ρ of xs and ys given zs (both ranks regressed on
/// zs's ranks, the residuals correlated); () where undefined.
fn partial_spearman(xs: Array, ys: Array, zs: Array) -> ?;
/// Its 95 % interval from `resamples` resamplings of whole clusters
/// (`clusters[i]` names row i's: its design), [lo, hi]; () where undefined.
fn partial_spearman_ci(xs: Array, ys: Array, zs: Array, clusters: Array, resamples: i64, seed: i64) -> ?;
/// Its two-sided permutation p-value ((1 + hits)/(1 + permutations)); ().
fn partial_spearman_p(xs: Array, ys: Array, zs: Array, permutations: i64, seed: i64) -> ?;
/// Holm's step-down adjustment of a family's p-values, in their order.
fn holm(ps: Array) -> Array;
/// Whether the values are constant to round-off (spread ≤ 1e-9 of the largest).
fn is_constant(xs: Array) -> bool;
fn min_of(xs: Array) -> f64;
fn max_of(xs: Array) -> f64;
fn sum_of(xs: Array) -> f64;
fn weighted_sum(xs: Array, weights: Array) -> f64;
/// (x − lo) / (hi − lo).
fn normalise(x: f64, lo: f64, hi: f64) -> f64;

// ---- design spaces ----------------------------------------------------
fn design_space() -> DesignSpace;
/// lo, lo + step, …, ≤ hi.
fn integer(space: DesignSpace, name: String, lo: i64, hi: i64, step: i64);
/// A real in [lo, hi].
fn float(space: DesignSpace, name: String, lo: f64, hi: f64);
/// A real in [lo, hi] on a lattice of `step`.
fn float(space: DesignSpace, name: String, lo: f64, hi: f64, step: f64);
/// One of `values`.
fn choice(space: DesignSpace, name: String, values: Array);
/// Number of variables.
fn get size(space: DesignSpace) -> i64;

// ---- optimisers (docs/studies.md, "Writing a study", lists their options) ---------
fn simulated_annealing() -> Optimiser;
fn simulated_annealing(options: Map) -> Optimiser;
fn grid() -> Optimiser;
fn grid(options: Map) -> Optimiser;
fn nsga2() -> Optimiser;
fn nsga2(options: Map) -> Optimiser;
fn sweep() -> Optimiser;
fn sweep(options: Map) -> Optimiser;
fn argmin_sa() -> Optimiser;
fn argmin_sa(options: Map) -> Optimiser;
fn nelder_mead() -> Optimiser;
fn nelder_mead(options: Map) -> Optimiser;
fn particle_swarm() -> Optimiser;
fn particle_swarm(options: Map) -> Optimiser;
/// Uniform random designs of the space, `batch` (8) at a time from `seed`.
fn random_sample() -> Optimiser;
fn random_sample(options: Map) -> Optimiser;
/// A Latin hypercube of `n` (100) designs from `seed`: one design in each of
/// n equal strata of every variable's range; `batch` (8) at a time; shardable.
fn latin_hypercube() -> Optimiser;
fn latin_hypercube(options: Map) -> Optimiser;
/// Any registered optimiser by name.
fn optimiser(name: String, options: Map) -> Optimiser;

// ---- the study --------------------------------------------------------
/// Declare the study: #{ space, objective: "fn name", optimiser, budget,
/// objectives: [names], context, finish: "fn name", stages: #{ label:
/// #{ objective: "fn name", objectives: [names], budget } } }. The objective is called as
/// `objective(design, context)` and returns a number, an array of numbers
/// or #{ value, report }. `finish(best, context)` runs once after the run;
/// its context holds `stages` (their best designs) and `evaluations` (every
/// evaluation: #{ design, values, report }); it may return `markdown`
/// (report.md), `files: #{ name: text }` and `scatter: [#{ file, title,
/// x_label, y_label, groups: #{ name: [[x, y], …] } }]`, written to the run
/// directory.
fn study(options: Map);
/// Declare a comparison instead (handopt compare): #{ space, objectives:
/// #{ label: "fn name", … }, optimiser, budget, context, hand, grasps,
/// hand_design: "fn name" }; every objective runs under the same optimiser,
/// budget and seeds, and the best designs are scored on one panel.
fn compare(options: Map);
