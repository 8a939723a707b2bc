//! Progress of the library's long computations on stderr: bars on a terminal (one per open
//! phase, nested phases below their parent), and one line per finished phase with its time when
//! stderr is not a terminal (so logs show where the time went). `--quiet` shows neither.

use crate::progress::Progress;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

struct Phase {
    name: String,
    bar: ProgressBar,
    started: Instant,
    total: Option<u64>,
    done: u64,
}

/// The command line's [`Progress`].
pub(crate) struct CliProgress {
    quiet: bool,
    terminal: bool,
    multi: MultiProgress,
    stack: Mutex<Vec<Phase>>,
}

impl CliProgress {
    /// Progress on stderr; nothing at all when `quiet`.
    pub(crate) fn new(quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let target = if quiet || !terminal {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        CliProgress {
            quiet,
            terminal,
            multi: MultiProgress::with_draw_target(target),
            stack: Mutex::new(Vec::new()),
        }
    }

    /// Prints a line on stderr without tearing the bars.
    pub(crate) fn println(&self, line: &str) {
        self.multi.suspend(|| eprintln!("{line}"));
    }

    /// Removes any bar left open (after an error).
    pub(crate) fn clear(&self) {
        let mut stack = self.stack.lock().unwrap_or_else(|p| p.into_inner());
        for p in stack.drain(..) {
            p.bar.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}

impl Progress for CliProgress {
    fn begin(&self, phase: &str, total: Option<u64>) {
        let mut stack = self.stack.lock().unwrap_or_else(|p| p.into_inner());
        let indent = "  ".repeat(stack.len());
        let bar = match total {
            Some(n) => {
                let b = ProgressBar::new(n);
                if let Ok(style) = ProgressStyle::with_template(
                    "{prefix} [{bar:32}] {pos}/{len} ({elapsed}, eta {eta}) {wide_msg}",
                ) {
                    b.set_style(style.progress_chars("=> "));
                }
                b
            }
            None => {
                let b = ProgressBar::new_spinner();
                if let Ok(style) =
                    ProgressStyle::with_template("{prefix} {spinner} ({elapsed}) {wide_msg}")
                {
                    b.set_style(style);
                }
                b
            }
        };
        bar.set_prefix(format!("{indent}{phase}"));
        let bar = self.multi.add(bar);
        if total.is_none() {
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
        }
        stack.push(Phase {
            name: phase.to_string(),
            bar,
            started: Instant::now(),
            total,
            done: 0,
        });
    }

    fn advance(&self, done: u64) {
        let mut stack = self.stack.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(p) = stack.last_mut() {
            p.done = done;
            p.bar.set_position(done);
        }
    }

    fn note(&self, message: &str) {
        let stack = self.stack.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(p) = stack.last() {
            p.bar.set_message(message.to_string());
        }
    }

    fn end(&self) {
        let mut stack = self.stack.lock().unwrap_or_else(|p| p.into_inner());
        let Some(p) = stack.pop() else {
            return;
        };
        p.bar.finish_and_clear();
        if !self.quiet && !self.terminal {
            let indent = "  ".repeat(stack.len());
            let steps = match p.total {
                Some(n) => format!(", {}/{n} steps", p.done),
                None => String::new(),
            };
            eprintln!(
                "sphereshape: {indent}{}: {:.2} s{steps}",
                p.name,
                p.started.elapsed().as_secs_f64()
            );
        }
    }
}
