//! Host-side half of the firmware example: puts `memory.x` on the linker's
//! path and renders the test frames that the firmware keeps in flash.

use std::{env, fs, path::PathBuf};

#[path = "frames/scene.rs"]
mod scene;

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));

    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=frames/scene.rs");

    let mut frames = vec![0u8; scene::FRAME_BYTES * scene::COUNT];
    for (i, frame) in frames.chunks_mut(scene::FRAME_BYTES).enumerate() {
        scene::render(i, frame);
    }
    fs::write(out.join("frames.rgb"), &frames).expect("write frames.rgb");
}
