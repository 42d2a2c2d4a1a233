//! Progress reporting for `mc.run`: an indicatif bar with sweeps/s, ETA,
//! energy and acceptance when stderr is a terminal, plain lines otherwise.

use super::handles::TraceRow;
use super::Ctx;
use indicatif::{ProgressBar, ProgressStyle};
use std::cell::Cell;

/// Progress of one run loop.
pub struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    total: u64,
    next_line: Cell<u64>,
}

impl Progress {
    /// Start reporting a loop from sweep `start` to `total`.
    pub fn new(ctx: &Ctx, start: u64, total: u64) -> Progress {
        let bar = if ctx.opts.progress_bar && !ctx.opts.quiet && total > start {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:30} {pos}/{len} sweeps  {per_sec}  ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b.set_position(start);
            Some(b)
        } else {
            None
        };
        Progress {
            plain: bar.is_none() && !ctx.opts.quiet,
            bar,
            total,
            next_line: Cell::new(start + (total / 10).max(1)),
        }
    }

    /// Report the state after a trace row.
    pub fn update(&self, n: u64, row: &TraceRow, seconds: f64, done: u64) {
        let msg = format!(
            "E {:.4}  v {:.4}  acc move {:.3} flip {:.3}",
            row.energy, row.reduced_volume, row.move_acceptance, row.flip_acceptance
        );
        if let Some(b) = &self.bar {
            b.set_position(n);
            b.set_message(msg);
        } else if self.plain && n >= self.next_line.get() {
            let rate = done as f64 / seconds.max(1e-9);
            eprintln!(
                "[flippy] sweep {n}/{}  {rate:.0} sweeps/s  {msg}",
                self.total
            );
            self.next_line.set(n + (self.total / 10).max(1));
        }
    }

    /// Close the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
