fn main() {
    eprintln!("autopilot: not wired yet");
    std::process::exit(2);
}
