//! Progress of a run: an `indicatif` bar on a terminal (count, evaluations/s,
//! best so far, ETA; redrawn at most 10 times a second), plain lines
//! otherwise (every 5 % of the budget), so logs stay readable.

use handopt_core::Error;
use handopt_optim::runner::{Evaluation, Observer};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::time::Instant;

/// The progress observer of `handopt run`.
pub struct Progress<'a> {
    bar: Option<ProgressBar>,
    out: &'a mut dyn Write,
    total: usize,
    every: usize,
    start: Instant,
}

impl<'a> Progress<'a> {
    /// A bar when stderr is a terminal and `interactive`, else plain lines to `out`.
    pub fn new(total: usize, interactive: bool, out: &'a mut dyn Write) -> Self {
        let bar = (interactive && crate::bar_on_stderr()).then(|| {
            let b = ProgressBar::with_draw_target(
                Some(total as u64),
                ProgressDrawTarget::stderr_with_hz(10),
            );
            b.set_style(
                ProgressStyle::with_template(
                    "[{bar:30}] {pos}/{len} {per_sec} best {msg} eta {eta}",
                )
                .expect("a valid template")
                .progress_chars("=> "),
            );
            b.set_message("—");
            b
        });
        Self {
            bar,
            out,
            total,
            every: (total / 20).max(1),
            start: Instant::now(),
        }
    }

    /// Clear the bar.
    pub fn finish(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Observer for Progress<'_> {
    fn observe(&mut self, e: &Evaluation) -> Result<(), Error> {
        let best = e.best.map_or("—".to_string(), |b| format!("{b:.6}"));
        match &self.bar {
            Some(b) => {
                b.set_position(e.index as u64);
                b.set_message(best);
            }
            None if e.index.is_multiple_of(self.every) || e.index == self.total => {
                let el = self.start.elapsed().as_secs_f64();
                let eta = el / e.index.max(1) as f64 * self.total.saturating_sub(e.index) as f64;
                let _ = writeln!(
                    self.out,
                    "evaluation {}/{} best {best} elapsed {el:.1} s eta {eta:.0} s",
                    e.index, self.total
                );
            }
            None => {}
        }
        Ok(())
    }
}
