//! Shared parts of the operations' statistics: the record of one operation with the files it
//! read and the process's peak memory ([`Stats`]), what the command line writes as its stats
//! JSON and the Python module returns as a dict (the file names `None` there), so that both have
//! the same keys by construction.

use serde::Serialize;

/// The statistics of one operation: the files it was computed from (`F`, a struct of
/// `Option<String>` fields, first in the JSON), its report (`R`, flattened) and the peak memory.
#[derive(Debug, Clone, Serialize)]
pub struct Stats<F, R> {
    /// The files (`None` each for data given as arrays, from Python).
    #[serde(flatten)]
    pub files: F,
    /// The operation's report.
    #[serde(flatten)]
    pub report: R,
    /// Peak resident memory of the process, bytes ([`peak_memory_bytes`]; absent off Linux).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_memory_bytes: Option<u64>,
}

impl<F: Default, R> Stats<F, R> {
    /// `report` with no files named (the command line names them) and the peak memory so far.
    pub fn new(report: R) -> Self {
        Stats {
            files: F::default(),
            report,
            peak_memory_bytes: peak_memory_bytes(),
        }
    }
}

/// The files of an operation on two surfaces with their parametrizations (align, register).
#[derive(Debug, Clone, Default, Serialize)]
pub struct PairFiles {
    /// Surface A's file.
    pub a: Option<String>,
    /// Surface B's file.
    pub b: Option<String>,
}

/// The files of an operation on a family of shapes (the means).
#[derive(Debug, Clone, Default, Serialize)]
pub struct MeanFiles {
    /// The inputs' names.
    pub inputs: Option<Vec<String>>,
    /// The picture's file, when one was drawn.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub png: Option<String>,
}

/// Peak resident memory of this process so far, bytes: the kernel's high-water mark of the
/// process's own address space (`VmHWM` of `/proc/self/status`, Linux). `getrusage`'s
/// `ru_maxrss` is not used because Linux carries the parent's peak across `fork` + `exec`, so a
/// command started from a large process (e.g. a Python benchmark) would report the parent's
/// memory. `None` where the file does not exist. From Python it is the Python process's peak.
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
