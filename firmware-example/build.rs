//! Host-side half of the firmware example: puts the memory map (`link/`) on
//! the linker's path as `memory.x` and renders the test frames that the
//! firmware keeps in flash.

use std::{env, fs, path::PathBuf};

#[path = "frames/scene.rs"]
mod scene;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));

    // The `stages` profiling build keeps extra buffers: it links against the
    // board's full RAM instead of the budget (see link/stages.x).
    let map = if env::var_os("CARGO_FEATURE_STAGES").is_some() {
        "link/stages.x"
    } else {
        "link/budget.x"
    };
    fs::copy(map, out.join("memory.x")).expect("copy the memory map");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=link");
    println!("cargo:rerun-if-changed=frames/scene.rs");

    let mut frames = vec![0u8; scene::FRAME_BYTES * scene::COUNT];
    for (i, frame) in frames.chunks_mut(scene::FRAME_BYTES).enumerate() {
        scene::render(i, frame);
    }
    fs::write(out.join("frames.rgb"), &frames).expect("write frames.rgb");
}
