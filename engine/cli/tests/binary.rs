//! The installed binary itself (the other tests run the CLI in-process):
//! it starts, prints its version and lists its metrics. Building this test
//! also builds `target/<profile>/handopt`, which `tests/slurm/smoke.sh` uses.

use std::process::Command;

#[test]
fn the_binary_starts_and_lists_its_metrics() {
    let exe = env!("CARGO_BIN_EXE_handopt");
    let v = Command::new(exe).arg("--version").output().unwrap();
    assert!(v.status.success());
    assert!(String::from_utf8_lossy(&v.stdout).starts_with("handopt "));
    let m = Command::new(exe).arg("metrics").output().unwrap();
    assert!(m.status.success());
    let text = String::from_utf8_lossy(&m.stdout);
    for id in ["pcr", "pgr", "pgr_margin", "q_eps", "unbalanced_torque"] {
        assert!(text.contains(id), "{id}: {text}");
    }
    let bad = Command::new(exe)
        .args(["eval", "no-such-file.toml"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
