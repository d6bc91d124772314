//! `beaconloc`: BLE RSSI indoor localization from the command line.
//!
//! The command line is declared here (clap derive: [`Cli`], [`Command`]);
//! each subcommand lives in its own file under [`cmd`] with its flags and
//! its run function, and what several share is in [`cmd::common`]. Raw
//! arguments become validated core configs before anything is read.
//! Exit codes: 0 success, 1 error, 2 bad usage. A closed pipe
//! (`beaconloc ... | head`) is not an error.

mod cmd;
mod live;
mod odom_lines;
mod progress;
mod table;

use std::io::Write;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Indoor robot localization from BLE beacon RSSI.
#[derive(Debug, Parser)]
#[command(name = "beaconloc", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the main job on the embedded default scenario (the thesis's lab:
    /// beacons A, B, C, the robot parked at 11 points) and print the method
    /// comparison. Needs no files.
    Demo(cmd::demo::DemoArgs),
    /// Estimate poses from a scenario folder and write poses.csv.
    Locate(Box<cmd::locate::LocateArgs>),
    /// Score poses.csv against the scenario's truth.csv.
    Evaluate(cmd::evaluate::EvaluateArgs),
    /// Fit path-loss models to calibration.csv (or, with --from-truth, to
    /// readings at known poses) and write an updated beacons.csv.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Write a simulated scenario folder from a preset or a configuration file.
    Simulate(cmd::simulate::SimulateArgs),
    /// Import a public recording (uji-ble-2018, danis-tetam) into scenario folders.
    Import(cmd::import::ImportArgs),
    /// Accuracy tables on imported public recordings (the README's "Results
    /// on public recordings").
    BenchDataset(Box<cmd::bench_dataset::BenchArgs>),
    /// Run a thesis chapter-5 experiment on simulated data and write its
    /// report folder (plots, CSVs, report.md).
    Experiment(cmd::experiment::ExperimentArgs),
    /// Replay a scenario through the streaming localizer and serve the map,
    /// beacons, particles, pose and ranges live to Foxglove over its
    /// WebSocket protocol (connect Foxglove to ws://127.0.0.1:8765).
    View(Box<cmd::view::ViewArgs>),
    /// Turn a bag (MCAP, rosbag2, ROS 1) into a scenario folder, or a scenario folder into an MCAP bag.
    Convert(cmd::convert::ConvertArgs),
    /// Run the ROS 2 node over DDS (needs the `ros` feature): live on
    /// `location_tag` and `odom`, or replaying a scenario or bag.
    #[cfg(feature = "ros")]
    Ros(Box<cmd::ros::RosArgs>),
    /// Show the BLE beacons in range as a live table (BlueZ).
    Scan(cmd::scan::ScanArgs),
    /// Append live BLE advertisements to a scenario folder (BlueZ).
    Record(cmd::record::RecordArgs),
    /// Localize live from BLE (--live) or replay a scenario (--replay)
    /// through the same streaming pipeline; poses as JSON lines and poses.csv.
    Run(Box<cmd::run::RunArgs>),
    /// Watch a laser localizer's poses (amcl_pose) against the BLE fixes and
    /// write the /initialpose re-initializations a disagreement calls for.
    Supervise(Box<cmd::supervise::SuperviseArgs>),
    /// Laser Monte Carlo localization (nav2_amcl) over a scenario's
    /// scans.csv, odometry and map, optionally fused with BLE (--ble).
    Mcl(Box<cmd::mcl::MclArgs>),
    /// Draw a scenario and a poses file: map, walls, beacons, each method's
    /// track against the truth, and the error over time (PNG or SVG).
    Plot(cmd::plot::PlotArgs),
    /// Learn a radio map from a survey or a recording with poses (`build`)
    /// and draw it (`plot`).
    Radiomap(cmd::radiomap::RadioMapArgs),
}

/// Runs the chosen subcommand.
fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Locate(a) => cmd::locate::run(*a),
        Command::Evaluate(a) => cmd::evaluate::run(a),
        Command::Calibrate(a) => cmd::calibrate::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Import(a) => cmd::import::run(a),
        Command::BenchDataset(a) => cmd::bench_dataset::run(*a),
        Command::Experiment(a) => cmd::experiment::run(a),
        Command::View(a) => cmd::view::run(*a),
        Command::Convert(a) => cmd::convert::run(a),
        #[cfg(feature = "ros")]
        Command::Ros(a) => cmd::ros::run(*a),
        Command::Scan(a) => cmd::scan::run(a),
        Command::Record(a) => cmd::record::run(a),
        Command::Run(a) => cmd::run::run(*a),
        Command::Supervise(a) => cmd::supervise::run(*a),
        Command::Mcl(a) => cmd::mcl::run(*a),
        Command::Plot(a) => cmd::plot::run(a),
        Command::Radiomap(a) => cmd::radiomap::run(a),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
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
            let usage = e.chain().any(|c| c.downcast_ref::<cmd::common::UsageError>().is_some());
            ExitCode::from(if usage { 2 } else { 1 })
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .filter_map(|c| c.downcast_ref::<std::io::Error>())
        .any(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}

#[cfg(test)]
mod tests {
    /// clap's own consistency checks (duplicate flags among flattened
    /// groups, e.g. `--beacons` in `ros` and in the bag flags, would fail).
    #[test]
    fn command_line_definition_is_consistent() {
        use clap::CommandFactory;
        crate::Cli::command().debug_assert();
    }

    /// `beaconloc locate DIR` with no flags runs every method with the
    /// core's default configuration (the map and walls come from data, with
    /// `--map` / `--walls`, and are not set here).
    #[test]
    fn locate_without_flags_is_the_core_default() {
        use clap::Parser;
        let cli = crate::Cli::try_parse_from(["beaconloc", "locate", "some/dir"]).unwrap();
        let crate::Command::Locate(a) = cli.command else { panic!("not locate") };
        assert_eq!(a.method.0, beaconloc::pipeline::Method::all());
        let configs = a.tuning.locate_configs(&a.filter).unwrap();
        assert_eq!(configs, vec![beaconloc::pipeline::LocateConfig::default()]);
        assert_eq!(a.tuning.models().unwrap().1, beaconloc::PathLossModel::DEFAULT);
    }
}
