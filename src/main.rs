//! The `sphereshape` command-line tool; see `sphereshape --help`.

mod cli;

fn main() -> std::process::ExitCode {
    cli::run()
}
