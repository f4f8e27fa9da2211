//! `tines`: run, validate, show and list behaviour trees.
//!
//! Exit status: 0 success, 1 the tree returned FAILURE, 2 bad input or usage,
//! 3 the tick limit was reached, 4 a tick overran the tick deadline, 128+N stopped by
//! signal N (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP) after halting running nodes.
//!
//! `eval`, `collect` and `inspect` are run by the `tines-eval` executable (see
//! [`tines_cli::external`]), so this one links no feeding crate.

use std::process::ExitCode;

fn main() -> ExitCode {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    match tines_cli::commands::dispatch(&argv) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("tines: {e}");
            ExitCode::from(2)
        }
    }
}
