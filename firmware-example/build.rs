//! Host-side half of the firmware example: puts `memory.x` on the linker's
//! path, renders the test frames that the firmware keeps in flash, and runs
//! goji-core (built for the host) on them to record the host's detections,
//! which the firmware compares with its own.

use std::fmt::Write as _;
use std::{env, fs, path::PathBuf};

#[path = "frames/scene.rs"]
mod scene;

#[path = "frames/run.rs"]
mod run;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));

    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=frames");

    let mut frames = vec![0u8; scene::FRAME_BYTES * scene::COUNT];
    let mut ws = Box::new(goji_core::pipeline::Workspace::new());
    // A Rust array of the canonical lines, so the firmware needs no text
    // parsing (whose str searching would bring panic paths along).
    let weights = run::weights();
    let mut expected = String::from("[\n");
    for (i, frame) in frames.chunks_mut(scene::FRAME_BYTES).enumerate() {
        scene::render(i, frame);
        expected.push_str("    [");
        for (_, config) in &run::CONFIGS {
            let line = match run::detect(&mut ws, &weights, config, frame, i) {
                Ok(d) => d.to_string(),
                Err(e) => format!("error: {e}"),
            };
            write!(expected, "{line:?}, ").expect("write to a String");
        }
        expected.push_str("],\n");
    }
    expected.push_str("]\n");
    fs::write(out.join("frames.rgb"), &frames).expect("write frames.rgb");
    fs::write(out.join("expected.rs"), expected).expect("write expected.rs");
}
