//! The README's first command flies `mpc-sitl demo`: walk that path through the real binary
//! (plant and autopilot as child processes over loopback UDP, free ports) and judge its summary.

use std::process::Command;

#[test]
fn demo_flies_the_letters_and_writes_its_summary_png_and_truth_log() {
    let out = std::env::temp_dir().join(format!("mpc-sitl-demo-test-{}", std::process::id()));
    let json = out.join("summary.json");
    let status = Command::new(env!("CARGO_BIN_EXE_mpc-sitl"))
        .args(["demo", "--out"])
        .arg(&out)
        .arg("--summary-json")
        .arg(&json)
        .status()
        .expect("run mpc-sitl demo");
    assert!(status.success(), "demo exited with {status}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let get = |k: &str| {
        summary[k]
            .as_f64()
            .unwrap_or_else(|| panic!("summary has no {k}"))
    };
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
