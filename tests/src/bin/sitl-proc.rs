//! `sitl-proc plant ARGS...` runs the plant, `sitl-proc autopilot ARGS...` the autopilot.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().collect();
    if args.len() < 2 {
        eprintln!("usage: sitl-proc plant|autopilot [ARGS...]");
        return ExitCode::from(2);
    }
    let which = args.remove(1);
    match which.as_str() {
        "plant" => sitl_plant::main_with_args(sitl_plant::Args::parse_from(args)),
        "autopilot" => autopilot::main_with_args(autopilot::Args::parse_from(args)),
        other => {
            eprintln!("sitl-proc: unknown process {other:?}");
            ExitCode::from(2)
        }
    }
}
