//! The `sphereshape` command-line tool; see `sphereshape --help`.

fn main() -> std::process::ExitCode {
    // Die quietly on a closed pipe (`sphereshape ... | head`) like other Unix tools, instead of
    // panicking in println!: Rust ignores SIGPIPE by default.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of a signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    sphereshape::run_cli()
}
