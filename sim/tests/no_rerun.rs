//! A `goji` built without the `rerun` feature refuses `--rrd`, `--connect` and `--rrd-ga` with an
//! error that says how to rebuild, and a non-zero exit: a recording is never silently skipped.
#![cfg(not(feature = "rerun"))]

use std::process::Command;

#[test]
fn recording_flags_fail_loudly_without_the_rerun_feature() {
    let dir = std::env::temp_dir().join(format!("goji-no-rerun-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("x.rrd");
    let rrd = rrd.to_str().unwrap();
    for args in [
        vec!["sim", "--length", "3", "--rrd", rrd],
        vec!["sim", "--length", "3", "--connect"],
        vec!["detect", "missing.png", "--rrd", rrd, "--rrd-ga"],
        vec!["eval", "missing-dir", "--connect", "127.0.0.1:9876"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_goji"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} exited 0");
        assert!(
            err.contains("built without the rerun feature; rebuild with --features rerun"),
            "{args:?}: {err}"
        );
    }
    assert!(!std::path::Path::new(rrd).exists(), "no file written");
}
