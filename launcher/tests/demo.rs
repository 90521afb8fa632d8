//! The README's first command flies `mpc-sitl demo`: walk that path through the real binary
//! (plant and autopilot as child processes over loopback UDP, free ports) and judge its summary.

use std::process::Command;

/// Run `mpc-sitl demo` with `args` into a fresh folder; its summary JSON and the folder.
fn demo(name: &str, args: &[&str]) -> (serde_json::Value, std::path::PathBuf) {
    let out = std::env::temp_dir().join(format!("mpc-sitl-{name}-{}", std::process::id()));
    let json = out.join("summary.json");
    let status = Command::new(env!("CARGO_BIN_EXE_mpc-sitl"))
        .arg("demo")
        .args(args)
        .arg("--out")
        .arg(&out)
        .arg("--summary-json")
        .arg(&json)
        .status()
        .expect("run mpc-sitl demo");
    assert!(status.success(), "demo {args:?} exited with {status}");
    let summary = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (summary, out)
}

fn number(summary: &serde_json::Value, k: &str) -> f64 {
    summary[k]
        .as_f64()
        .unwrap_or_else(|| panic!("summary has no {k}"))
}

#[test]
fn demo_flies_the_letters_and_writes_its_summary_png_and_truth_log() {
    let (summary, out) = demo("demo-test", &[]);
    let get = |k: &str| number(&summary, k);
    // Bounds a few times the measured flight (0.17 / 1.18 cm, 1.68 cm, 0.31 cm): they catch a
    // regression of the path, the controller or the metrics without depending on the machine.
    assert!(get("rms_cross_track_m") < 0.01, "{summary}");
    assert!(get("max_cross_track_m") < 0.04, "{summary}");
    assert!(get("max_corner_miss_m") < 0.04, "{summary}");
    assert!(get("rms_alt_err_m") < 0.02, "{summary}");
    assert!(get("max_tilt_rad") < 0.06, "{summary}");
    assert!(get("sim_s") > 40.0 && get("wall_s") > 0.0, "{summary}");
    assert!(
        get("mass_est_kg").abs() < 0.1,
        "no payload, no extra mass: {summary}"
    );
    let png = std::fs::read(out.join("path.png")).expect("the demo writes its PNG");
    assert_eq!(&png[1..4], b"PNG");
    let truth =
        std::fs::read_to_string(out.join("truth.csv")).expect("the demo keeps the truth log");
    assert!(truth.lines().count() > 4000, "a whole flight at 100 Hz");
}

/// The README's other demo paths, S4 and S5 in one flight: the nonlinear MPC with a 1.14 kg
/// payload added at 20 s (measured: 0.22 / 0.79 cm cross-track, estimate 1.140 kg).
#[test]
fn demo_with_the_nmpc_and_a_payload_estimates_the_mass_and_keeps_the_path() {
    let args = [
        "--controller",
        "nonlinear",
        "--payload-kg",
        "1.14",
        "--payload-at",
        "20",
    ];
    let (summary, _) = demo("demo-nmpc-test", &args);
    let get = |k: &str| number(&summary, k);
    assert!(get("rms_cross_track_m") < 0.01, "{summary}");
    assert!(get("max_cross_track_m") < 0.04, "{summary}");
    assert!(get("rms_alt_err_m") < 0.02, "{summary}");
    assert!(get("fallback_count") == 0.0, "{summary}");
    assert!((get("mass_true_kg") - 1.14).abs() < 1e-9, "{summary}");
    assert!((get("mass_est_kg") - 1.14).abs() < 0.05, "{summary}");
}
