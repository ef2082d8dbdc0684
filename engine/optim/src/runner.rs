//! The batch runner: ask a batch, evaluate the new designs in parallel,
//! tell the results back in proposal order. The optimisers are
//! deterministic given their seed and see results in the same order on any
//! number of threads, so a run is bit-identical on 1 or N threads.
//!
//! A cache keyed by the exact design means no design is evaluated twice;
//! the budget counts distinct evaluations. Resuming replays a recorded
//! trace: the optimiser is rebuilt from its seed and every evaluation the
//! trace holds is told from the record instead of recomputed, so the
//! continued run is bit-identical to an uninterrupted one.

use handopt_core::{
    Design, DesignSpace, Error, EvaluationFailed, Objective, Optimiser, Point, Told,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub use handopt_core::Scored;

/// What the objective returns for one design.
pub type Outcome = Result<Scored, String>;

/// One evaluation as the observer sees it.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// 1-based count of distinct evaluations.
    pub index: usize,
    /// The point (projected into the space).
    pub x: Vec<f64>,
    /// The named design.
    pub design: Design,
    /// Objective values or the error.
    pub result: Outcome,
    /// Taken from the resume trace rather than computed.
    pub replayed: bool,
    /// Wall time of the evaluation (0 when replayed).
    pub seconds: f64,
    /// Best first objective so far.
    pub best: Option<f64>,
}

/// A recorded evaluation, for resuming.
#[derive(Clone, Debug)]
pub struct Recorded {
    /// The point.
    pub x: Vec<f64>,
    /// Its outcome.
    pub result: Outcome,
}

/// Run limits.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Distinct evaluations.
    pub budget: usize,
    /// Worker threads.
    pub threads: usize,
    /// Stop after this many batches in a row with nothing new to evaluate.
    pub max_idle_batches: usize,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            budget: 100,
            threads: 1,
            max_idle_batches: 1000,
        }
    }
}

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The evaluation budget is spent.
    Budget,
    /// The optimiser has nothing more to propose.
    Finished,
    /// The optimiser kept proposing designs already evaluated.
    Exhausted,
    /// Stopped from outside (Ctrl-C).
    Interrupted,
}

impl Termination {
    /// Lower-case name for reports.
    pub fn name(&self) -> &'static str {
        match self {
            Termination::Budget => "budget",
            Termination::Finished => "finished",
            Termination::Exhausted => "exhausted",
            Termination::Interrupted => "interrupted",
        }
    }
}

/// Outcome of a run.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Why it ended.
    pub termination: Termination,
    /// Distinct evaluations (including replayed ones).
    pub evaluations: usize,
    /// Proposals told (including cache hits).
    pub proposals: usize,
    /// Proposals answered from the cache.
    pub cache_hits: usize,
    /// Evaluations that failed.
    pub failures: usize,
    /// The optimiser's best point and values.
    pub best: Option<Point>,
    /// Its non-dominated front (multi-objective optimisers).
    pub front: Vec<Point>,
    /// Wall time (s).
    pub seconds: f64,
}

/// Something that watches evaluations as they are told: the trace writer,
/// the progress bar, the history behind the plots.
pub trait Observer {
    /// One evaluation, in proposal order. An error stops the run.
    fn observe(&mut self, e: &Evaluation) -> Result<(), Error>;
}

/// The evaluation loop of a run, configured step by step:
///
/// ```no_run
/// # use handopt_optim::runner::Executor;
/// # fn f(opt: &mut dyn handopt_core::Optimiser, space: &handopt_core::DesignSpace,
/// #      objective: &dyn handopt_core::Objective) {
/// let summary = Executor::new(space, objective).budget(500).threads(2).run(opt);
/// # }
/// ```
pub struct Executor<'a> {
    space: &'a DesignSpace,
    objective: &'a dyn Objective,
    opts: RunOptions,
    replay: Vec<Recorded>,
    stop: Option<&'a AtomicBool>,
    observers: Vec<&'a mut dyn Observer>,
}

impl<'a> Executor<'a> {
    /// A run of `objective` over `space` with the default options.
    pub fn new(space: &'a DesignSpace, objective: &'a dyn Objective) -> Self {
        Self {
            space,
            objective,
            opts: RunOptions::default(),
            replay: Vec::new(),
            stop: None,
            observers: Vec::new(),
        }
    }
    /// Distinct evaluations.
    pub fn budget(mut self, n: usize) -> Self {
        self.opts.budget = n;
        self
    }
    /// Worker threads.
    pub fn threads(mut self, n: usize) -> Self {
        self.opts.threads = n;
        self
    }
    /// Evaluations to tell from a trace instead of computing them.
    pub fn replay(mut self, records: Vec<Recorded>) -> Self {
        self.replay = records;
        self
    }
    /// A flag that stops the run at the next batch boundary.
    pub fn stop_flag(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }
    /// Watch every evaluation.
    pub fn observe(mut self, o: &'a mut dyn Observer) -> Self {
        self.observers.push(o);
        self
    }
    /// Run `opt` to its budget (or until it finishes or is stopped).
    pub fn run(mut self, opt: &mut dyn Optimiser) -> Result<Summary, Error> {
        let never = AtomicBool::new(false);
        let stop = self.stop.unwrap_or(&never);
        let mut failed: Option<Error> = None;
        let observers = &mut self.observers;
        let summary = run(
            opt,
            self.space,
            self.objective,
            &self.opts,
            &self.replay,
            stop,
            &mut |e| {
                for o in observers.iter_mut() {
                    if let Err(x) = o.observe(e) {
                        failed.get_or_insert(x);
                    }
                }
            },
        )?;
        failed.map_or(Ok(summary), Err)
    }
}

fn key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Evaluate one design, timing it. A panic in the objective (a bug in a
/// metric) fails this evaluation, not the run; non-finite values fail it too.
fn evaluate_one(space: &DesignSpace, objective: &dyn Objective, x: &[f64]) -> (Outcome, f64) {
    let t = Instant::now();
    let d = space.design(x);
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| objective.evaluate(&d)));
    let r = match caught.unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        Err(format!(
            "internal error while evaluating this design: {what}"
        ))
    }) {
        Ok(v) if v.values.iter().any(|x| !x.is_finite()) => Err(format!(
            "the objective returned a non-finite value {:?}",
            v.values
        )),
        r => r,
    };
    (r, t.elapsed().as_secs_f64())
}

/// Run an optimiser to its budget.
pub fn run(
    opt: &mut dyn Optimiser,
    space: &DesignSpace,
    objective: &dyn Objective,
    opts: &RunOptions,
    replay: &[Recorded],
    stop: &AtomicBool,
    on: &mut dyn FnMut(&Evaluation),
) -> Result<Summary, Error> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.max(1))
        .build()
        .map_err(|e| Error::Failed(format!("thread pool: {e}")))?;
    let t_start = Instant::now();
    let mut cache: HashMap<Vec<u64>, Outcome> = HashMap::new();
    let mut s = Summary {
        termination: Termination::Finished,
        evaluations: 0,
        proposals: 0,
        cache_hits: 0,
        failures: 0,
        best: None,
        front: Vec::new(),
        seconds: 0.0,
    };
    let mut best: Option<f64> = None;
    let mut idle = 0;
    loop {
        if s.evaluations >= opts.budget {
            s.termination = Termination::Budget;
            break;
        }
        if stop.load(Ordering::SeqCst) {
            s.termination = Termination::Interrupted;
            break;
        }
        let asked: Vec<Vec<f64>> = opt
            .ask(space)
            .into_iter()
            .map(|x| space.project(&x))
            .collect();
        if asked.is_empty() {
            s.termination = Termination::Finished;
            break;
        }
        let (new, told) = fresh(&asked, &cache, opts.budget - s.evaluations);
        let batch = Batch {
            asked: &asked,
            new: &new,
            done: s.evaluations,
        };
        let outcomes = batch.outcomes(&pool, space, objective, replay)?;
        idle = if new.is_empty() { idle + 1 } else { 0 };
        for (&i, (r, replayed, secs)) in new.iter().zip(outcomes) {
            s.evaluations += 1;
            s.failures += usize::from(r.is_err());
            if let Ok(v) = &r {
                if best.is_none_or(|b| v.values[0] < b) {
                    best = Some(v.values[0]);
                }
            }
            on(&Evaluation {
                index: s.evaluations,
                x: asked[i].clone(),
                design: space.design(&asked[i]),
                result: r.clone(),
                replayed,
                seconds: secs,
                best,
            });
            cache.insert(key(&asked[i]), r);
        }
        s.proposals += told;
        s.cache_hits += told - new.len();
        opt.tell(&told_results(&asked[..told], &cache));
        if idle >= opts.max_idle_batches {
            s.termination = Termination::Exhausted;
            break;
        }
    }
    s.best = opt.best();
    s.front = opt.front();
    s.seconds = t_start.elapsed().as_secs_f64();
    Ok(s)
}

/// The proposals of a batch to evaluate: the first occurrence of each point
/// not in the cache, up to `left` of them (the budget left). Returns their
/// indices in `asked` and how many of `asked` are told back (all, or those
/// before the budget ran out).
fn fresh(
    asked: &[Vec<f64>],
    cache: &HashMap<Vec<u64>, Outcome>,
    left: usize,
) -> (Vec<usize>, usize) {
    let mut new: Vec<usize> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, x) in asked.iter().enumerate() {
        let k = key(x);
        if cache.contains_key(&k) || seen.contains(&k) {
            continue;
        }
        if new.len() >= left {
            return (new, i);
        }
        seen.insert(k);
        new.push(i);
    }
    (new, asked.len())
}

/// A batch's new points (`new`, indices into `asked`), the run having
/// made `done` evaluations before them.
struct Batch<'a> {
    asked: &'a [Vec<f64>],
    new: &'a [usize],
    done: usize,
}

impl Batch<'_> {
    /// The outcome of each new point, with whether it was replayed and its
    /// seconds: from the trace being resumed where it reaches (which must
    /// hold the same points), the rest computed in parallel.
    fn outcomes(
        &self,
        pool: &rayon::ThreadPool,
        space: &DesignSpace,
        objective: &dyn Objective,
        replay: &[Recorded],
    ) -> Result<Vec<(Outcome, bool, f64)>, Error> {
        let replayed = replay.len().saturating_sub(self.done).min(self.new.len());
        let mut out = Vec::with_capacity(self.new.len());
        for (slot, &i) in self.new[..replayed].iter().enumerate() {
            let r = &replay[self.done + slot];
            if key(&r.x) != key(&self.asked[i]) {
                return Err(Error::Failed(format!(
                    "resume: evaluation {} of the trace is {:?} but the run now proposes {:?}; the script, the seed or handopt changed since the trace was written",
                    self.done + slot + 1,
                    r.x,
                    self.asked[i]
                )));
            }
            out.push((r.result.clone(), true, 0.0));
        }
        let computed: Vec<(Outcome, f64)> = pool.install(|| {
            self.new[replayed..]
                .par_iter()
                .map(|&i| evaluate_one(space, objective, &self.asked[i]))
                .collect()
        });
        out.extend(computed.into_iter().map(|(r, secs)| (r, false, secs)));
        Ok(out)
    }
}

/// What the optimiser is told for the points `told`, every one of them in
/// the cache (evaluated in this batch or before).
fn told_results(told: &[Vec<f64>], cache: &HashMap<Vec<u64>, Outcome>) -> Vec<Told> {
    told.iter()
        .map(
            |x| match cache.get(&key(x)).expect("told points are evaluated") {
                Ok(v) => Ok(v.values.clone()),
                Err(e) => Err(EvaluationFailed(e.clone())),
            },
        )
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Grid, GridConfig};
    use handopt_core::Variable;

    #[test]
    fn a_panicking_objective_fails_one_evaluation_not_the_run() {
        let space =
            DesignSpace::with_variables(vec![Variable::integer("n", 0, 3, 1).unwrap()]).unwrap();
        let mut g = Grid::new(GridConfig::default(), &space).unwrap();
        let objective = |d: &Design| -> Outcome {
            let n = d.get("n").unwrap();
            if n == 2.0 {
                panic!("bad design {n}");
            }
            Ok(vec![n].into())
        };
        let mut errors = Vec::new();
        let s = run(
            &mut g,
            &space,
            &objective,
            &RunOptions {
                budget: 10,
                threads: 2,
                max_idle_batches: 1,
            },
            &[],
            &AtomicBool::new(false),
            &mut |e| {
                if let Err(m) = &e.result {
                    errors.push(m.clone());
                }
            },
        )
        .unwrap();
        assert_eq!(s.evaluations, 4);
        assert_eq!(s.failures, 1);
        assert!(errors[0].contains("bad design 2"), "{errors:?}");
        assert_eq!(s.best.unwrap().x, vec![0.0]);
    }
}
