//! Optional progress reporting for long computations.
//!
//! The long entry points (`param::parametrize`, `register::register`, `register::register_to`,
//! `register::group::register_group`, `pipeline::chain`, `pipeline::ablate`, `pipeline::study`)
//! take a `&dyn Progress` as their last argument; [`Silent`] reports nothing
//! (`parametrize(&mesh, &opts, &Silent)`). A computation announces its phases in
//! order (`begin`), moves within a phase (`advance`, `note`) and closes it (`end`); phases do not
//! nest within one computation, but a pipeline announces its own phase and the stages it calls
//! announce theirs inside it, so an implementation may keep a stack. Implementations decide what
//! to show: the command line draws bars on a terminal and one line per finished phase with its
//! time otherwise; [`Silent`] shows nothing.
//!
//! A phase with a number of steps advances to it before it ends: a phase whose steps run in
//! parallel counts them with a `StepCounter`, and a loop that may stop early (converged
//! sweeps, Newton rounds) reports its total when it stops, the remaining steps not being
//! needed. So a finished phase always reads `total/total`.
//!
//! The calls come from the computing thread, at most a few hundred times a second, so an
//! implementation may do I/O; the one exception is `advance` through a `StepCounter`, which
//! rayon workers call one at a time (under the counter's lock) while its phase is the innermost
//! open one.

use std::sync::Mutex;

/// Receives the progress of a computation. Every method has a no-op default.
pub trait Progress: Sync {
    /// A phase starts: its name (e.g. `"decimation"`, `"vertex splits"`, `"final sweeps"`) and
    /// its number of steps when known.
    fn begin(&self, phase: &str, total: Option<u64>) {
        let _ = (phase, total);
    }
    /// `done` steps of the current phase are complete (monotone within a phase).
    fn advance(&self, done: u64) {
        let _ = done;
    }
    /// A short status of the current phase (e.g. `"sweep 12: objective 0.300125"`), shown
    /// next to its bar; not a log line.
    fn note(&self, message: &str) {
        let _ = message;
    }
    /// The current phase is finished.
    fn end(&self) {}
}

/// Reports nothing: the default of every plain entry point.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

/// Runs `f` inside a phase `name`: `begin`, then `f`, then `end` (also when `f` fails).
pub(crate) fn phase<T>(
    progress: &dyn Progress,
    name: &str,
    total: Option<u64>,
    f: impl FnOnce() -> T,
) -> T {
    progress.begin(name, total);
    let out = f();
    progress.end();
    out
}

/// Counts the steps of the current phase when they finish on several threads (the items of a
/// rayon parallel map): each [`step`](StepCounter::step) adds one and reports the new count with
/// [`Progress::advance`], both under one lock, so the counts reported are 1, 2, ... in order
/// whatever the thread. The work inside a step must report to [`Silent`] (its own phases would
/// interleave with the other threads').
pub(crate) struct StepCounter<'a> {
    progress: &'a dyn Progress,
    done: Mutex<u64>,
}

impl<'a> StepCounter<'a> {
    /// A counter at 0 reporting to `progress` (whose current phase it counts).
    pub(crate) fn new(progress: &'a dyn Progress) -> Self {
        StepCounter {
            progress,
            done: Mutex::new(0),
        }
    }

    /// One more step is complete.
    pub(crate) fn step(&self) {
        let mut done = self.done.lock().unwrap_or_else(|p| p.into_inner());
        *done += 1;
        self.progress.advance(*done);
    }

    /// The steps counted so far.
    #[cfg(test)]
    fn done(&self) -> u64 {
        *self.done.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Forwards to `progress` with every count shifted by `by`: several runs of one counted
/// computation in sequence within one phase (run `j` of `n`-step runs reports through
/// `Offset::new(progress, j * n)`, and the phase's total is the sum of the runs' steps).
/// Notes are forwarded; phases begun inside are forwarded unchanged.
pub(crate) struct Offset<'a> {
    progress: &'a dyn Progress,
    by: u64,
}

impl<'a> Offset<'a> {
    /// `progress` with its counts shifted by `by`.
    pub(crate) fn new(progress: &'a dyn Progress, by: u64) -> Self {
        Offset { progress, by }
    }
}

impl Progress for Offset<'_> {
    fn begin(&self, phase: &str, total: Option<u64>) {
        self.progress.begin(phase, total);
    }
    fn advance(&self, done: u64) {
        self.progress.advance(self.by + done);
    }
    fn note(&self, message: &str) {
        self.progress.note(message);
    }
    fn end(&self) {
        self.progress.end();
    }
}

#[cfg(test)]
mod tests {
    use super::{Progress, StepCounter};
    use rayon::prelude::*;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Seen(Mutex<Vec<u64>>);

    impl Progress for Seen {
        fn advance(&self, done: u64) {
            self.0.lock().unwrap().push(done);
        }
    }

    #[test]
    fn a_step_counter_reports_every_count_in_order_from_parallel_workers() {
        let seen = Seen::default();
        let steps = StepCounter::new(&seen);
        let out: Vec<u64> = (0..200u64)
            .into_par_iter()
            .map(|i| {
                steps.step();
                i * 2
            })
            .collect();
        assert_eq!(out.len(), 200);
        assert_eq!(steps.done(), 200);
        assert_eq!(*seen.0.lock().unwrap(), (1..=200).collect::<Vec<u64>>());
    }
}
