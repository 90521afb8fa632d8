use clap::Parser;

fn main() -> std::process::ExitCode {
    sitl_plant::main_with_args(sitl_plant::Args::parse())
}
