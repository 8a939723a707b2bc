//! A global allocator that measures, per thread, the peak of the bytes a call holds.
//!
//! Wraps the system allocator. While [`measure`] runs a closure on a thread, every allocation
//! and free on that thread moves a counter of live bytes (relative to the start) and its peak
//! is returned. Threads are separate, so the tests of this binary can run in parallel. Readers
//! run on the calling thread (none uses rayon), so nothing they allocate escapes the count.
//!
//! A reader that allocates for what a header claims rather than for what the file holds would
//! ask for gigabytes and might abort the process before any assertion runs; so when the live
//! count first exceeds the limit given to [`measure`], the input is saved to the file given
//! with it first (with the counting suspended, so the write itself is not counted).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

pub struct Tracking;

#[global_allocator]
static GLOBAL: Tracking = Tracking;

thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
    static LIMIT: Cell<isize> = const { Cell::new(isize::MAX) };
    /// The input of the current call and where to save it: raw parts, valid while `ACTIVE`.
    static INPUT: Cell<(*const u8, usize)> = const { Cell::new((std::ptr::null(), 0)) };
    static SAVE_TO: Cell<(*const u8, usize)> = const { Cell::new((std::ptr::null(), 0)) };
}

fn record(delta: isize) {
    let _ = ACTIVE.try_with(|active| {
        if !active.get() {
            return;
        }
        let live = LIVE.get() + delta;
        LIVE.set(live);
        if live > PEAK.get() {
            PEAK.set(live);
            if live > LIMIT.get() && PEAK.get() - delta <= LIMIT.get() {
                active.set(false);
                save_input();
                active.set(true);
            }
        }
    });
}

/// Writes the current input to its file (counting is off while this runs).
fn save_input() {
    let (p, n) = INPUT.get();
    let (s, m) = SAVE_TO.get();
    if p.is_null() || s.is_null() {
        return;
    }
    // SAFETY: both were set from live slices by `measure`, which outlive the call.
    let (input, to) = unsafe {
        (
            std::slice::from_raw_parts(p, n),
            std::slice::from_raw_parts(s, m),
        )
    };
    let Ok(to) = std::str::from_utf8(to) else {
        return;
    };
    let to = Path::new(to);
    if let Some(dir) = to.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    let _ = std::fs::write(to, input);
}

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record(layout.size() as isize);
        System.alloc(layout)
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record(layout.size() as isize);
        System.alloc_zeroed(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        record(-(layout.size() as isize));
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record(new_size as isize - layout.size() as isize);
        System.realloc(ptr, layout, new_size)
    }
}

/// Ends the measurement of [`measure`] when dropped, also when `f` panics, so that no pointer
/// to the input outlives the call.
struct Stop;

impl Drop for Stop {
    fn drop(&mut self) {
        ACTIVE.set(false);
        INPUT.set((std::ptr::null(), 0));
        SAVE_TO.set((std::ptr::null(), 0));
    }
}

/// Runs `f` on this thread and returns its result with the peak of the bytes it held at once
/// (allocated and not yet freed, counted from the start of the call). If the count exceeds
/// `limit`, `input` is first written to `save_to` (nothing is written if it is empty).
pub fn measure<T>(input: &[u8], limit: usize, save_to: &str, f: impl FnOnce() -> T) -> (T, usize) {
    INPUT.set((input.as_ptr(), input.len()));
    if !save_to.is_empty() {
        SAVE_TO.set((save_to.as_ptr(), save_to.len()));
    }
    LIMIT.set(limit.min(isize::MAX as usize) as isize);
    LIVE.set(0);
    PEAK.set(0);
    ACTIVE.set(true);
    let stop = Stop;
    let out = f();
    drop(stop);
    (out, PEAK.get().max(0) as usize)
}
