//! `servolaw sim` as a user runs it: no arguments but a plot file, and JSON output.

use std::process::Command;

/// The default run (the Panda, Cartesian PD swapped to operational space) finishes,
/// prints a JSON summary with the documented keys and one swap, and writes an SVG.
#[test]
fn sim_with_no_arguments_finishes_and_writes_its_plot() {
    let dir = std::env::temp_dir().join(format!("servolaw-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plot = dir.join("default.svg");
    let out = Command::new(env!("CARGO_BIN_EXE_servolaw"))
        .args(["sim", "--format", "json", "--plot"])
        .arg(&plot)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "scenario",
        "law",
        "robot",
        "duration_s",
        "cycles",
        "tracking",
        "torque",
        "status_counts",
        "events",
        "swaps",
        "deadline_misses",
        "cycle_ns",
        "ops",
    ] {
        assert!(v.get(key).is_some(), "missing `{key}`");
    }
    assert_eq!(v["scenario"], "default");
    assert_eq!(v["cycles"], 3000);
    assert_eq!(v["swaps"].as_array().map(Vec::len), Some(1));
    assert_eq!(v["swaps"][0]["to"], "operational_space");
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Joint torques"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario file with a misspelt key is refused with exit code 1 and a message
/// naming the file and the key.
#[test]
fn a_bad_scenario_file_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("servolaw-sim-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    std::fs::write(&file, "duration = 1.0\nrate = 5\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_servolaw"))
        .args(["sim", "--scenario"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("rate"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
