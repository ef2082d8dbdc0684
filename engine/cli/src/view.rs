//! `handopt view FILE [--design D] [--grasp G]... [--sim RESULT.json]
//! [--tendon-force N] --out view.html`: one self-contained HTML file with a
//! 3-D view of each grasp (`handopt_view`), with its simulation played back
//! when `--sim` gives one.

use crate::args::ClosingArgs;
use clap::Args;
use handopt_core::Error;
use handopt_sim::SimOptions;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub on: ClosingArgs,
    /// The JSON of `handopt simulate --json` (with `--trajectory` to play
    /// the phases back) of this hand: its grasps are shown simulated.
    #[arg(long, value_name = "RESULT.json")]
    pub sim: Option<PathBuf>,
    /// The page to write (.html).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: &ViewArgs, out: &mut dyn Write) -> Result<(), Error> {
    if a.out
        .extension()
        .is_none_or(|e| !e.eq_ignore_ascii_case("html"))
    {
        return Err(Error::input(
            "--out",
            a.out.display().to_string(),
            "a path ending in .html",
        ));
    }
    let (hand, arg, grasps) = a.on.load()?;
    let sims = match &a.sim {
        Some(p) => handopt_view::sim::read(p, &hand)?,
        None => Vec::new(),
    };
    // The model's forces at the simulation's own effort (like with like).
    let mut opts = SimOptions {
        tendon_force_n: a.on.tendon_force,
        ..SimOptions::default()
    };
    if let Some(s) = sims.first() {
        opts.tendon_force_n = s.tendon_force_n.unwrap_or(opts.tendon_force_n);
        opts.stroke_m = s.stroke_m;
    }
    opts.check()?;
    let view =
        handopt_view::build(&hand, &arg.design, &grasps, &sims, &opts).map_err(|e| arg.blame(e))?;
    let title = format!("{} — handopt view", hand.spec.name);
    let page = handopt_view::html(&view, &title);
    crate::write_atomic(&a.out, page.as_bytes())?;
    let frames: usize = view
        .grasps
        .iter()
        .filter_map(|g| g.sim.as_ref())
        .flat_map(|s| &s.phases)
        .map(|p| p.frames.len())
        .sum();
    let _ = writeln!(
        out,
        "wrote {} ({} grasps, {} simulated, {frames} frames, {:.2} MB)",
        a.out.display(),
        view.grasps.len(),
        view.grasps.iter().filter(|g| g.sim.is_some()).count(),
        page.len() as f64 / 1e6
    );
    Ok(())
}
