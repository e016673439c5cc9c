//! `servolaw check`: exit codes 0 (clean, warnings allowed), 1 (errors), 2 (usage or
//! I/O), and never 101 (a panic) on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn servolaw(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_servolaw"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run servolaw")
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

/// A fresh scratch directory for this test.
fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("servolaw-cli-check-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn clean_laws_exit_0_at_6_and_7_dof() {
    for dof in ["6", "7"] {
        let o = servolaw(&[
            "check",
            "algorithms/pd.law",
            "algorithms/computed_torque.law",
            "algorithms/operational_space.law",
            "--dof",
            dof,
        ]);
        assert_eq!(code(&o), 0, "{}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn warnings_alone_exit_0() {
    let o = servolaw(&["check", "tests/lang/err/warn_unused_let.law"]);
    assert_eq!(code(&o), 0);
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning[W0002]"));
}

#[test]
fn stdlib_files_check_on_their_own() {
    let o = servolaw(&["check", "stdlib/integral.law", "stdlib/lead_lag.law"]);
    assert_eq!(code(&o), 0, "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn errors_exit_1_with_rustc_like_text() {
    let o = servolaw(&["check", "tests/lang/err/add_joint_to_task_space.law"]);
    assert_eq!(code(&o), 1);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("error[E0060]"), "{err}");
    assert!(err.contains("add_joint_to_task_space.law:"), "{err}");
}

#[test]
fn json_format_lists_codes_and_positions() {
    let o = servolaw(&[
        "check",
        "--format",
        "json",
        "tests/lang/err/index_out_of_range.law",
    ]);
    assert_eq!(code(&o), 1);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let first = &v[0];
    assert_eq!(first["code"], "E0054");
    assert_eq!(first["severity"], "error");
    // `z[6]` is on line 6 of the file; the index starts after `tau_act = z * z[`.
    assert_eq!(first["line"], 6);
    assert_eq!(first["col"], 21);
}

#[test]
fn size_option_binds_a_size_variable() {
    let dir = scratch("size");
    let f = dir.join("m.law");
    std::fs::write(&f, "law m {\n space joint;\n rate 1 kHz;\n feedback z : vec[n];\n param w : vec[m] = 1;\n out tau_act : vec[n];\n tau_act = z * w[0];\n}\n").unwrap();
    assert_eq!(code(&servolaw(&["check", path(&f)])), 1);
    assert_eq!(code(&servolaw(&["check", path(&f), "--size", "m=3"])), 0);
}

/// `--dof 100000` once reached the lowering, which keeps a `diag[n]` as n×n entries,
/// and aborted on an 80 GB allocation. Every subcommand now takes sizes in 1..=256,
/// the language's limit, and a law whose own text is larger gets E0029.
#[test]
fn sizes_above_the_limit_are_refused_not_allocated() {
    for cmd in ["check", "ops", "clif", "ports"] {
        let o = servolaw(&[cmd, "algorithms/pid.law", "--dof", "100000"]);
        assert_eq!(code(&o), 2, "{cmd}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("out of range 1..=256"));
    }
    let o = servolaw(&["check", "algorithms/pid.law", "--size", "n=257"]);
    assert_eq!(code(&o), 2);
    assert_eq!(
        code(&servolaw(&["check", "algorithms/pid.law", "--dof", "256"])),
        0
    );
    let o = servolaw(&["ops", "tests/lang/err/size_above_limit.law"]);
    assert_eq!(code(&o), 1);
    assert!(String::from_utf8_lossy(&o.stderr).contains("error[E0029]"));
}

#[test]
fn missing_file_exits_2_with_its_name() {
    let o = servolaw(&["check", "no/such/file.law"]);
    assert_eq!(code(&o), 2);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such/file.law"));
}

#[test]
fn non_utf8_file_exits_2() {
    let dir = scratch("utf8");
    let f = dir.join("bad.law");
    std::fs::write(&f, [b'l', b'a', b'w', b' ', 0xff, 0xfe, b'{']).unwrap();
    let o = servolaw(&["check", path(&f)]);
    assert_eq!(code(&o), 2);
    assert!(String::from_utf8_lossy(&o.stderr).contains("not UTF-8"));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(code(&servolaw(&["check"])), 2);
    assert_eq!(code(&servolaw(&["check", "x.law", "--size", "m"])), 2);
    assert_eq!(code(&servolaw(&["check", "x.law", "--format", "xml"])), 2);
}

#[test]
fn garbage_never_panics() {
    let dir = scratch("garbage");
    let inputs: [&[u8]; 6] = [
        b"",
        b"law",
        b"law x { space joint; rate 1 kHz; out tau_act : vec[n]; tau_act = ((((((((((;",
        b"\xef\xbb\xbf law \xe2\x82\xac { }",
        b"fn f(x: vec[k]) -> vec[k] { return f(x); }",
        b"}}}}]]]]))));;;;@@@@",
    ];
    for (k, bytes) in inputs.iter().enumerate() {
        let f = dir.join(format!("g{k}.law"));
        std::fs::write(&f, bytes).unwrap();
        let c = code(&servolaw(&["check", path(&f)]));
        assert!(c == 0 || c == 1, "input {k}: exit {c}");
    }
    let deep = dir.join("deep.law");
    std::fs::write(
        &deep,
        format!(
            "law d {{ tau_act = {}z{}; }}",
            "(".repeat(100_000),
            ")".repeat(100_000)
        ),
    )
    .unwrap();
    assert_eq!(code(&servolaw(&["check", path(&deep)])), 1);
}
