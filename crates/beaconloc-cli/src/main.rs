//! `beaconloc`: BLE RSSI indoor localization from the command line.
//!
//! Raw arguments (clap) are turned into validated core configs in
//! [`config`], then each subcommand runs. Exit codes: 0 success, 1 error,
//! 2 bad usage. A closed pipe (`beaconloc ... | head`) is not an error.

mod config;
mod cmd;
mod cmd_convert;
#[cfg(feature = "ros")]
mod cmd_ros;
mod cmd_bench;
mod cmd_import;
mod cmd_truth;
mod cmd_experiment;
mod cmd_simulate;
mod cmd_view;
mod cmd_record;
mod cmd_run;
mod cmd_scan;
mod cmd_supervise;
mod cmd_mcl;
mod live;
mod progress;
mod table;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = match config::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cmd::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if is_broken_pipe(&e) {
                return ExitCode::SUCCESS;
            }
            let mut err = std::io::stderr().lock();
            let _ = writeln!(err, "error: {e}");
            for cause in e.chain().skip(1) {
                let _ = writeln!(err, "  caused by: {cause}");
            }
            let usage = e.chain().any(|c| c.downcast_ref::<config::UsageError>().is_some());
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}
