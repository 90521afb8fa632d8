//! `autopilot`: see [`autopilot::Args`] (`--help`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    autopilot::main_with_args(autopilot::Args::parse())
}
