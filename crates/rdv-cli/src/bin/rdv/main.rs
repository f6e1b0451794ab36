//! The `rdv` command line (see README.md and docs/cli.md).
//!
//! Exit codes: 0 converged (`certify`: certified local optimum); 3 finished
//! without convergence (output still written; `certify`: feasible but not
//! certified); 4 (`certify`) infeasible; 2 bad input; 1 internal error.

/// Prints to standard output and returns the error (`?`) if it is closed
/// or fails: a command never panics on its output.
macro_rules! out {
    ($($t:tt)*) => { rdv_cli::files::print_out(&format!($($t)*))? };
}

/// [`out!`] with a newline.
macro_rules! outln {
    ($($t:tt)*) => { rdv_cli::files::print_out(&(format!($($t)*) + "\n"))? };
}

/// Prints to standard error, ignoring failures.
macro_rules! err {
    ($($t:tt)*) => { rdv_cli::files::print_err(&format!($($t)*)) };
}

/// [`err!`] with a newline.
macro_rules! errln {
    ($($t:tt)*) => { rdv_cli::files::print_err(&(format!($($t)*) + "\n")) };
}

mod campaign;
mod certify;
mod companion;
mod inspect;
mod outputs;
mod progress;
mod scenario;
mod simulate;
mod solve;
mod sweep;

use clap::Parser;
use rdv_cli::args::{Cli, Command};
use rdv_cli::error::Error;
use std::process::ExitCode;

/// Runs a parsed command line.
fn run(cli: Cli) -> Result<ExitCode, Error> {
    match cli.command {
        Command::Solve(a) => solve::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Campaign(a) => campaign::run(a),
        Command::Companion(a) => companion::run(a),
        Command::Certify(a) => certify::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Scenario(a) => scenario::print(a),
        Command::Check(a) => scenario::check(a),
    }
}

/// The exit code of a run that finished: 0 if it converged, else 3.
fn finished(converged: bool) -> ExitCode {
    if converged {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    }
}

/// The error for the offline tools in a build without them.
#[cfg(not(feature = "certify"))]
fn without_certify() -> Error {
    Error::Usage(
        "this rdv was built without the certify feature (the offline certificate and polish)"
            .to_string(),
    )
}

/// A command-line error in the one error style: clap's text without its
/// own `error: ` prefix, its usage and hint kept on the following lines.
fn usage_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let text = text.trim_end();
    text.strip_prefix("error: ").unwrap_or(text).to_string()
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            // --help and --version
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            errln!("rdv: error: {}", usage_message(&e));
            return ExitCode::from(2);
        }
    };
    // the companion stops cleanly on a signal itself (last STATUSTEXT,
    // log written); every other command removes its temporaries and exits
    if !matches!(cli.command, Command::Companion(_)) {
        if let Err(e) = rdv_cli::temporary::remove_on_signals() {
            errln!("rdv: warning: no signal handler ({e}): a kill may leave a temporary file");
        }
    }
    match run(cli) {
        Ok(code) => code,
        // a closed pipe ends the command quietly, as SIGPIPE would
        Err(Error::ClosedOutput) => ExitCode::from(141),
        Err(e) => {
            errln!("rdv: error: {e}");
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(1))
        }
    }
}
