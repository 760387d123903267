//! Bit-exact: the Cortex-M7 firmware (under QEMU's mps2-an500) must print
//! exactly the detections goji-core computes on this host for the same
//! frames, seeds, weights and configuration.
//!
//! The frames are rendered again here by the renderer the firmware's
//! `build.rs` uses, and the detector call is the one the firmware makes
//! (`firmware-example/frames/run.rs`), so the only difference between the
//! two sides is the platform.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` target. Without
//! QEMU the test fails when `CI=true` and is skipped (with a message)
//! otherwise.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "../../firmware-example/frames/scene.rs"]
mod scene;

#[path = "../../firmware-example/frames/run.rs"]
mod run;

/// Generous: the whole run is a few hundred million guest instructions.
const QEMU_TIMEOUT: Duration = Duration::from_secs(900);

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware-example")
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

fn have_qemu() -> bool {
    Command::new("qemu-system-arm")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// `cargo run --release` in `firmware-example/`: builds for the M7 and runs
/// the binary through the QEMU runner of its `.cargo/config.toml`.
/// Returns (exit success, stdout).
fn run_firmware() -> (bool, String) {
    let dir = firmware_dir();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&dir)
        .args(["run", "--release", "--locked", "--quiet"])
        // Its own target dir: the outer `cargo test` may hold ours, and host
        // flags must not leak into the cross build.
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("CARGO_BUILD_RUSTFLAGS")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    let mut child = cmd.spawn().expect("spawn cargo run in firmware-example");
    let mut stdout = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).map(|_| s)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for cargo run") {
            break status;
        }
        if start.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            panic!("firmware run exceeded {QEMU_TIMEOUT:?}; killed");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = reader
        .join()
        .expect("reader thread")
        .expect("firmware stdout is UTF-8");
    (status.success(), out)
}

/// The host's canonical line for every frame and configuration, keyed as
/// the firmware prints them: `(frame, config name, line)`.
fn host_lines() -> Vec<(usize, String, String)> {
    let mut ws = Box::new(goji_core::pipeline::Workspace::new());
    let weights = run::weights();
    let mut rgb = vec![0u8; scene::FRAME_BYTES];
    let mut lines = Vec::new();
    for i in 0..scene::COUNT {
        scene::render(i, &mut rgb);
        for (name, config) in &run::CONFIGS {
            let line = match run::detect(&mut ws, &weights, config, &rgb, i) {
                Ok(d) => d.to_string(),
                Err(e) => format!("error: {e}"),
            };
            lines.push((i, (*name).to_owned(), line));
        }
    }
    lines
}

#[test]
fn firmware_detections_match_the_host_bit_for_bit() {
    if !have_qemu() {
        assert!(
            !in_ci(),
            "qemu-system-arm is missing in CI: the firmware bit-exact test cannot run \
             (install it: apt-get install -y qemu-system-arm)"
        );
        eprintln!("SKIPPED firmware bit-exact test: qemu-system-arm not found (install it to run)");
        return;
    }

    let host = host_lines();
    let (ok, out) = run_firmware();
    let board: Vec<(usize, String, String)> = out
        .lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("frame ")?;
            let (key, text) = rest.split_once(": ")?;
            let (idx, name) = key.split_once(' ')?;
            Some((idx.parse().ok()?, name.to_owned(), text.to_owned()))
        })
        .filter(|(_, name, _)| run::CONFIGS.iter().any(|(n, _)| n == name))
        .collect();

    assert_eq!(
        board.len(),
        host.len(),
        "expected one detection line per frame and configuration from the firmware; output:\n{out}"
    );
    for (b, h) in board.iter().zip(&host) {
        assert_eq!(
            (b.0, &b.1),
            (h.0, &h.1),
            "runs out of order; output:\n{out}"
        );
        assert_eq!(
            b.2, h.2,
            "frame {} ({}): firmware and host differ\n board: {}\n host:  {}",
            h.0, h.1, b.2, h.2
        );
    }
    assert!(ok, "the firmware exited with failure; output:\n{out}");
    assert!(
        out.lines()
            .any(|l| l == format!("result: {0}/{0} runs match the host", host.len())),
        "the firmware did not confirm its own comparison; output:\n{out}"
    );
}
